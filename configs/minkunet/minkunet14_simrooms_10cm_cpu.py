# MinkUNet14 on SimRooms, 10 cm voxels, sized to train to a plateau on a 2-core CPU.
# Against minkunet18_simrooms_5cm.py: depth 14 (one block per stage), planes 16-32-64-128 | 128-64-48-48
# and a 16-channel stem (about 1/4 of the widths), 10 cm instead of 5 cm voxels, batch 4, and 1500
# iterations of OneCycle (lr 1e-2) instead of 600 epochs. Rooms keep the SimRooms 40k points.
_base_ = ['../_base_/models/minkunet18.py', '../_base_/datasets/simrooms_seg.py', '../_base_/default_runtime.py']

model = dict(voxel_size=0.1,
             backbone=dict(depth=14, planes=(16, 32, 64, 128, 128, 64, 48, 48), init_channels=16))
train_dataloader = dict(batch_size=4, dataset=dict(cache_samples=True))
val_dataloader = dict(batch_size=4, dataset=dict(cache_samples=True))

optimizer = dict(type='AdamW', lr=1e-2, weight_decay=0.01)
scheduler = dict(type='OneCycleLR', pct_start=0.1, div_factor=25.0, final_div_factor=1e3, cycle_momentum=False)
train_cfg = dict(by_epoch=False, max_iters=1500, val_interval=150)
default_hooks = dict(logger=dict(type='LoggerHook', interval=25),
                     checkpoint=dict(type='CheckpointHook', interval=150, save_best='auto'))
