# SECOND on KITTI (Yan et al. 2018): MMDetection3D's SECOND sparse encoder (16-32-64-64, output 128) on the
# 0.05 x 0.05 x 0.1 m grid, SECOND 2D backbone (128, 256; 5 + 5 layers) + SECOND-FPN, with the CenterPoint
# head instead of the anchor head the thesis used (no Anchor3DHead here).
_base_ = './../centerpoint/centerpoint_voxelnet_kitti.py'
model = dict(backbone=dict(
    middle_encoder=dict(_delete_=True, type='SparseEncoder', base_channels=16, output_channels=128,
                        encoder_channels=((16,), (32, 32, 32), (64, 64, 64), (64, 64, 64)),
                        encoder_paddings=((1,), (1, 1, 1), (1, 1, 1), ((1, 1, 0), 1, 1)), attention=None),
    backbone=dict(type='SECOND', out_channels=(128, 256), layer_nums=(5, 5), layer_strides=(1, 2)),
    neck=dict(type='SECONDFPN', out_channels=(256, 256), upsample_strides=(1, 2))))
