# MinkUNet18 semantic segmentor (MinkowskiEngine ResUNet18 layout: stem k=5 with 32 channels, 4 strided
# encoder stages, 4 decoder stages with inverse convs and skips; planes 32-64-128-256 | 256-128-96-96).
# The Segmentor voxelises (voxel_size, metres), averages x, y, z, r, g, b per voxel and projects the
# voxel labels back to the points. Attention variants set model.backbone.attention (see configs/minkunet).
model = dict(
    type='Segmentor',
    num_classes=20,
    in_channels=6,          # x, y, z, r, g, b
    voxel_size=0.05,
    backbone=dict(type='MinkUNet', depth=18, attention=None, attention_stride=2),
    head=dict(type='SegHead', loss=dict(type='CrossEntropyLoss', ignore_index=-1)),
)
