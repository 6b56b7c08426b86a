# MinkUNet18 on ScanNet v2, 5 cm voxels, + the thesis's Global Hierarchical Attention block after the
# decoder's 2x-stride stage (configs/_base_/attention/minkunet_gha.py).
_base_ = ['./minkunet18_scannet_5cm.py', '../_base_/attention/minkunet_gha.py']
