# Sim3DLidar, nuScenes-like preset: one 32-beam LiDAR 1.84 m up on a car in a street with parked and
# moving cars, pedestrians on the sidewalks and cyclists. Frame: the LiDAR, ground at z = -1.84.
dataset_type = 'Sim3DLidar'
class_names = ['car', 'pedestrian', 'cyclist']
sim3d_common = dict(type=dataset_type, preset='nuscenes', classes=class_names, seq_len=50, label_every=5,
                    num_scans=1, min_box_points=1, max_box_range=50.0)
train_dataloader = dict(batch_size=2, num_workers=0, shuffle=True,
                        dataset=dict(**sim3d_common, split='train', num_samples=500, seed=0))
val_dataloader = dict(batch_size=2, num_workers=0, shuffle=False,
                      dataset=dict(**sim3d_common, split='val', num_samples=100, seed=0))
test_dataloader = dict(batch_size=2, num_workers=0, shuffle=False,
                       dataset=dict(**sim3d_common, split='test', num_samples=200, seed=0))
