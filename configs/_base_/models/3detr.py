# 3DETR for ScanNet (Misra et al. 2021): PointNet++ set abstraction to 2048 points, 3-layer transformer
# encoder (d = 256, FFN 128, 4 heads; the attention type is the only thing the variants change),
# 8-layer decoder (d = 256, FFN 256, 4 heads) with 256 FPS queries, axis-aligned boxes, Hungarian matching
# on class + GIoU costs, auxiliary losses at every decoder layer. Loss weights: 3DETR's ScanNet recipe
# (its scripts/scannet_*.sh: GIoU loss 1, no-object class 0.25), not its main.py defaults (GIoU 0, 0.2).
model = dict(
    type='ThreeDETR',
    class_names=['cabinet', 'bed', 'chair', 'sofa', 'table', 'door', 'window', 'bookshelf', 'picture', 'counter',
                 'desk', 'curtain', 'refrigerator', 'showercurtain', 'toilet', 'sink', 'bathtub', 'garbagebin'],
    in_channels=6,  # x, y, z, r, g, b
    num_points=2048, sa_radius=0.2, sa_num_samples=64, sa_channels=(64, 128, 256),
    encoder=dict(type='AttentionBlock', attention=dict(type='Full'), channels=256, ffn_channels=128, num_layers=3,
                 num_heads=4, attn_dropout=0.1, ffn_dropout=0.1, pos_embed=None),
    encoder_pooling=None,
    head=dict(type='ThreeDETRHead', num_queries=256, channels=256, ffn_channels=256, num_layers=8, num_heads=4,
              dropout=0.1, axis_aligned=True,
              matcher=dict(cost_class=1.0, cost_center=0.0, cost_giou=2.0),
              loss_weights=dict(cls=1.0, center=5.0, size=1.0, giou=1.0),
              no_object_weight=0.25,
              test_cfg=dict(score_threshold=0.05, nms_iou_threshold=0.25, min_points_in_box=5,
                            per_class_proposal=True, max_per_sample=None)),
)
