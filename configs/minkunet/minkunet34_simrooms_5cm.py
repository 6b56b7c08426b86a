# MinkUNet34 on SimRooms (synthetic ScanNet-like rooms), 5 cm voxels: the CNN-only baseline of thesis table 7.1; everything but the
# depth comes from the MinkUNet18 config.
_base_ = './minkunet18_simrooms_5cm.py'
model = dict(backbone=dict(depth=34))
