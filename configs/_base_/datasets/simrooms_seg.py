# SimRooms for semantic segmentation: the 20 ScanNet benchmark classes, mIoU with per-class IoU, and the
# augmentation of the segmentation configs (random 6 m room crop, rotation about z, scaling).
from lidar3d.datasets.scannet_classes import SEG_CLASSES as _SCANNET_SEG_CLASSES  # the 20 benchmark classes
_base_ = './simrooms.py'
seg_class_names = list(_SCANNET_SEG_CLASSES)
train_pipeline = [
    dict(type='RandomRoomCrop', crop_size=6.0, min_points=20000, seed=0),
    dict(type='GlobalRotScaleTrans', rot_range=[-3.14159265, 3.14159265], scale_ratio_range=[0.9, 1.1], seed=0),
    dict(type='PointShuffle', seed=0),
]
train_dataloader = dict(dataset=dict(pipeline=train_pipeline))
val_evaluator = dict(type='SegMetric', classes=seg_class_names)
test_evaluator = val_evaluator
