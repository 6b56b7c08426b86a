# VoxelNet / SECOND encoder for BEV detectors (MMDetection3D's CenterPoint-nuScenes 0.1 m layout):
# dynamic mean VFE -> sparse encoder (16-32-64-128 channels, three stride-2 stages) -> BEV ->
# SECOND (128, 256) -> SECOND-FPN (256 + 256). A detector config uses it as
#   model = dict(type='CenterPoint', backbone=voxelnet_backbone, ...)
# or overrides model.backbone.* (attention: model.backbone.middle_encoder.attention=dict(...)).
voxel_size = (0.1, 0.1, 0.2)
point_cloud_range = (-51.2, -51.2, -5.0, 51.2, 51.2, 3.0)
voxelnet_backbone = dict(
    type='VoxelNet',
    in_channels=5,          # x, y, z, intensity, time lag
    voxel_size=voxel_size,
    point_cloud_range=point_cloud_range,
    voxel_encoder=dict(type='MeanVFE'),
    middle_encoder=dict(type='SparseEncoder', base_channels=16, output_channels=128,
                        encoder_channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (128, 128)),
                        encoder_paddings=((1, 1, 1), (1, 1, 1), ((1, 1, 0), 1, 1), (1, 1)),
                        attention=None),
    backbone=dict(type='SECOND', out_channels=(128, 256), layer_nums=(5, 5), layer_strides=(1, 2)),
    neck=dict(type='SECONDFPN', out_channels=(256, 256), upsample_strides=(1, 2)),
)
