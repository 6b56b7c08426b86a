# PointNet++ (SSG) segmentation on SimRooms, sized to train to a plateau on a 2-core CPU. Against
# pointnet2_ssg_simrooms_seg.py: half the widths in every set-abstraction and feature-propagation level,
# batch 4 of 8192-point rooms, and 1500 iterations of cosine AdamW (lr 2e-3) instead of 200 epochs.
# Evaluated on the val / test rooms sampled to 8192 points, as it trains.
_base_ = './pointnet2_ssg_simrooms_seg.py'

model = dict(backbone=dict(sa_channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (128, 128, 256)),
                           fp_channels=((128, 128), (128, 128), (128, 64), (64, 64, 64))),
             head=dict(channels=(64,)))
train_dataloader = dict(batch_size=4, dataset=dict(cache_samples=True))
val_dataloader = dict(dataset=dict(cache_samples=True))
optimizer = dict(lr=2e-3)
train_cfg = dict(_delete_=True, by_epoch=False, max_iters=1500, val_interval=150)
default_hooks = dict(logger=dict(type='LoggerHook', interval=25),
                     checkpoint=dict(type='CheckpointHook', interval=150, save_best='auto'))
