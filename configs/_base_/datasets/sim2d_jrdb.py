# Sim2DLaser, JRDB preset (merged 360 deg laser, 1091 beams, 15 Hz): synthetic, generated on the fly.
# Every frame is labelled (JRDB labels the laser at every point-cloud frame); num_scans=10 for DR-SPAAM.
# The loaders are sim2d_drow.py's: only the world's settings differ.
_base_ = './sim2d_drow.py'
sim2d_common = dict(preset='jrdb', label_every=1)
