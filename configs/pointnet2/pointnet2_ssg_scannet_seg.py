# PointNet++ (SSG) semantic segmentation on ScanNet v2 (20 classes); training crops are the ScanNet base's
# 6 m RandomRoomCrop (MMDetection3D uses 1.5 m blocks); mIoU on the full validation scenes.
_base_ = ['../_base_/models/pointnet2_seg_ssg.py', '../_base_/datasets/scannet_seg.py', '../_base_/default_runtime.py']

optimizer = dict(type='AdamW', lr=1e-3, weight_decay=0.01)
scheduler = dict(type='CosineAnnealing', eta_min_ratio=1e-2)
train_cfg = dict(by_epoch=True, max_epochs=200, val_interval=10)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=10, save_best='auto'))
