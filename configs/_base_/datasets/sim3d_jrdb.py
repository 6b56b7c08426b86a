# Sim3DLidar, JRDB-like preset: a robot with two 16-beam LiDARs (upper/lower) in a campus plaza full of
# people, plus the paired 360 deg 2D laser (1091 beams at 0.35 m) and a calibrated front camera with a
# noisy person detector. Persons only, as in JRDB. Frame: robot base, ground at z = -0.75.
dataset_type = 'Sim3DLidar'
class_names = ['pedestrian']
sim3d_common = dict(type=dataset_type, preset='jrdb', classes=class_names, seq_len=50, label_every=5,
                    num_scans=1, min_box_points=1, max_box_range=30.0)
train_dataloader = dict(batch_size=2, num_workers=0, shuffle=True,
                        dataset=dict(**sim3d_common, split='train', num_samples=500, seed=0))
val_dataloader = dict(batch_size=2, num_workers=0, shuffle=False,
                      dataset=dict(**sim3d_common, split='val', num_samples=100, seed=0))
test_dataloader = dict(batch_size=2, num_workers=0, shuffle=False,
                       dataset=dict(**sim3d_common, split='test', num_samples=200, seed=0))
