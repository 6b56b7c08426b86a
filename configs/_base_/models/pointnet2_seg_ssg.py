# PointNet++ (single-scale grouping) semantic segmentor, MMDetection3D's ScanNet layout: 4 set
# abstraction levels (1024/256/64/16 centres, radii 0.1-0.8 m) and 4 feature propagation levels back to
# every input point.
model = dict(
    type='Segmentor',
    num_classes=20,
    in_channels=6,          # x, y, z, r, g, b
    backbone=dict(type='PointNet2', num_points=(1024, 256, 64, 16), radii=(0.1, 0.2, 0.4, 0.8),
                  num_samples=(32, 32, 32, 32),
                  sa_channels=((32, 32, 64), (64, 64, 128), (128, 128, 256), (256, 256, 512)),
                  fp_channels=((256, 256), (256, 256), (256, 128), (128, 128, 128))),
    head=dict(type='SegHead', channels=(128,), dropout=0.5,
              loss=dict(type='CrossEntropyLoss', ignore_index=-1)),
)
