# ScanNet v2 semantic segmentation, the 20 benchmark classes (NYU40 mapping), mIoU with per-class IoU.
# Raw release in data/scannet/{scans,meta_data}; prepare the fast layout with
#   python tools/create_data.py scannet --root data/scannet
from lidar3d.datasets.scannet_classes import SEG_CLASSES as _SCANNET_SEG_CLASSES  # the 20 benchmark classes
_base_ = './scannet.py'
seg_class_names = list(_SCANNET_SEG_CLASSES)
train_pipeline = [
    dict(type='RandomRoomCrop', crop_size=6.0, min_points=20000, seed=0),
    dict(type='GlobalRotScaleTrans', rot_range=[-3.14159265, 3.14159265], scale_ratio_range=[0.9, 1.1], seed=0),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, flip_ratio_bev_vertical=0.5, seed=0),
    dict(type='PointShuffle', seed=0),
]
train_dataloader = dict(batch_size=2)
val_evaluator = dict(type='SegMetric', classes=seg_class_names)
test_evaluator = val_evaluator
