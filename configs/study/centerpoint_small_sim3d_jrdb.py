# A CPU-sized CenterPoint for the synthetic 2D-vs-3D study (persons only, Sim3DLidar JRDB-like preset):
# 0.16 m x 0.16 m x 0.25 m voxels over +-12.8 m (80 cached frames), narrow sparse encoder / SECOND / FPN. The thesis-sized model
# is configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb.py (0.05 m grid), for a GPU.
_base_ = ['../_base_/default_runtime.py']
pc_range = [-12.8, -12.8, -1.0, 12.8, 12.8, 1.5]
model = dict(
    type='CenterPoint', class_names=['pedestrian'],
    backbone=dict(type='VoxelNet', in_channels=4, voxel_size=[0.16, 0.16, 0.25], point_cloud_range=pc_range,
                  middle_encoder=dict(type='SparseEncoder', base_channels=8, output_channels=32,
                                      encoder_channels=((8,), (16, 16)), encoder_paddings=((1,), (1, 1))),
                  backbone=dict(type='SECOND', out_channels=(32, 64), layer_nums=(1, 1), layer_strides=(1, 2)),
                  neck=dict(type='SECONDFPN', out_channels=(32, 32), upsample_strides=(1, 2))),
    head=dict(type='CenterHead', tasks=None, with_velocity=False, code_weights=[1.0] * 8, share_channels=32,
              head_channels=32, test_cfg=dict(max_per_task=200, score_threshold=0.05, nms_type='circle',
                                               nms_radius=0.4, post_max_size=100)))
sim = dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=40, label_every=2, num_scans=1,
           min_box_points=1, max_box_range=12.8)
train_dataloader = dict(batch_size=2, num_workers=0, shuffle=True,
                        dataset=dict(type='CachedDataset', drop_keys=(), dataset=dict(sim, split='train', num_samples=80)))
val_dataloader = dict(batch_size=2, num_workers=0, shuffle=False, dataset=dict(sim, split='val', num_samples=20))
val_evaluator = dict(type='JRDBMetric', kinds=('bev', 'centroid'), settings=('default',))
optimizer = dict(type='AdamW', lr=2e-3, weight_decay=0.01)
scheduler = dict(type='OneCycleLR', pct_start=0.3, div_factor=10.0, final_div_factor=100.0)
train_cfg = dict(by_epoch=False, max_iters=200, val_interval=200)
grad_clip = dict(max_norm=35.0)
default_hooks = dict(logger=dict(type='LoggerHook', interval=20),
                     checkpoint=dict(type='CheckpointHook', interval=200, save_best=None))
