# 3DETR on the synthetic rooms (SimRooms: ScanNet's 18 detection classes, axis-aligned boxes, x y z r g b),
# trains and evaluates with no download. Same model and recipe as 3detr_scannet.py, shorter schedule.
_base_ = ['../_base_/models/3detr.py', '../_base_/datasets/simrooms.py', '../_base_/default_runtime.py']
optimizer = dict(type='AdamW', lr=5e-4, weight_decay=0.1)
scheduler = [dict(type='LinearWarmup', start_factor=0.01, end=5), dict(type='CosineAnnealing', eta_min_ratio=0.01)]
train_cfg = dict(by_epoch=True, max_epochs=200, val_interval=10)
grad_clip = dict(max_norm=0.1)
val_evaluator = dict(type='ScanNetDetMetric', iou_thresholds=[0.25, 0.5])
test_evaluator = val_evaluator
