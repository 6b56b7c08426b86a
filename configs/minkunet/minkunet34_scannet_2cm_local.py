# MinkUNet34 on ScanNet v2, 2 cm voxels, + the thesis's local (3x3x3 window) block after the
# decoder's 4x-stride stage (configs/_base_/attention/minkunet_local.py).
_base_ = ['./minkunet34_scannet_2cm.py', '../_base_/attention/minkunet_local.py']
model = dict(backbone=dict(attention_stride=4))   # 2 cm voxels: after the 4x-stride stage
