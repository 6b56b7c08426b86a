# Sim3DLidar, JRDB-like preset: a robot with two 16-beam LiDARs (upper/lower) in a campus plaza full of
# people, plus the paired 360 deg 2D laser (1091 beams at 0.35 m) and a calibrated front camera with a
# noisy person detector. Persons only, as in JRDB. Frame: robot base, ground at z = -0.75.
# The loaders are sim3d_nuscenes.py's: only the world's settings differ.
_base_ = './sim3d_nuscenes.py'
class_names = ['pedestrian']
sim3d_common = dict(preset='jrdb', classes=class_names, max_box_range=30.0)
