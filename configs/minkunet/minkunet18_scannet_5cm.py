# MinkUNet18 on ScanNet v2, 5 cm voxels: the CNN-only baseline of thesis table 7.1.
# AdamW + one-cycle, lr 1e-2, weight decay 0.01, 600 epochs, batch 8; random rotation, scaling, cropping.
_base_ = ['../_base_/models/minkunet18.py', '../_base_/datasets/scannet_seg.py', '../_base_/default_runtime.py',
          '../_base_/schedules/adamw_onecycle_600e.py']

model = dict(voxel_size=0.05)
train_dataloader = dict(batch_size=8)
