# MinkUNet18 on SimRooms (synthetic ScanNet-like rooms), 5 cm voxels: the CNN-only baseline of thesis table 7.1.
# AdamW + one-cycle, lr 1e-2, weight decay 0.01, 600 epochs, batch 8; random rotation, scaling, cropping.
_base_ = ['../_base_/models/minkunet18.py', '../_base_/datasets/simrooms_seg.py', '../_base_/default_runtime.py']

model = dict(voxel_size=0.05)
train_dataloader = dict(batch_size=8)
val_dataloader = dict(batch_size=4)

optimizer = dict(type='AdamW', lr=1e-2, weight_decay=0.01)
scheduler = dict(type='OneCycleLR', pct_start=0.1, div_factor=25.0, final_div_factor=1e3, cycle_momentum=False)
train_cfg = dict(by_epoch=True, max_epochs=600, val_interval=10)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=10, save_best='auto'))
