# PointNet++ (SSG) semantic segmentation on SimRooms: 8192 points per room crop, 20 classes.
_base_ = ['../_base_/models/pointnet2_seg_ssg.py', '../_base_/datasets/simrooms_seg.py', '../_base_/default_runtime.py']

train_pipeline = [
    dict(type='GlobalRotScaleTrans', rot_range=[-3.14159265, 3.14159265], scale_ratio_range=[0.9, 1.1], seed=0),
    dict(type='PointShuffle', seed=0),
]
train_dataloader = dict(batch_size=8, dataset=dict(num_points=8192, pipeline=train_pipeline))
val_dataloader = dict(dataset=dict(num_points=8192))
test_dataloader = dict(dataset=dict(num_points=8192))

optimizer = dict(type='AdamW', lr=1e-3, weight_decay=0.01)
scheduler = dict(type='CosineAnnealing', eta_min_ratio=1e-2)
train_cfg = dict(by_epoch=True, max_epochs=200, val_interval=10)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=10, save_best='auto'))
