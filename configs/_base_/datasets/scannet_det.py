# ScanNet v2 3D detection, the 18 benchmark classes with axis-aligned boxes, mAP@0.25 and mAP@0.5.
# Prepare with: python tools/create_data.py scannet --root data/scannet
_base_ = './scannet.py'
class_names = ['cabinet', 'bed', 'chair', 'sofa', 'table', 'door', 'window', 'bookshelf', 'picture', 'counter',
               'desk', 'curtain', 'refrigerator', 'showercurtain', 'toilet', 'sink', 'bathtub', 'garbagebin']
train_pipeline = [
    # flips and a z-rotation by a multiple of 90 degrees keep boxes axis-aligned
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, flip_ratio_bev_vertical=0.5, seed=0),
    dict(type='GlobalRotScaleTrans', rot_range=[0.0, 0.0], scale_ratio_range=[0.9, 1.1], seed=0),
    dict(type='PointShuffle', seed=0),
]
val_evaluator = dict(type='ScanNetDetMetric', class_names=class_names, iou_thresholds=[0.25, 0.5])
test_evaluator = val_evaluator
