# MinkUNet34, 2 cm voxels (otherwise as the 5 cm baseline). Attention variants run at 4x voxel stride.
_base_ = './minkunet34_simrooms_5cm.py'

model = dict(voxel_size=0.02, backbone=dict(attention_stride=4))
