# MinkUNet18 on ScanNet v2, 5 cm voxels, + the thesis's local (3x3x3 window) block after the
# decoder's 2x-stride stage (configs/_base_/attention/minkunet_local.py).
_base_ = ['./minkunet18_scannet_5cm.py', '../_base_/attention/minkunet_local.py']
