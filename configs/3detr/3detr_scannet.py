# 3DETR on ScanNet v2 detection (18 classes, axis-aligned boxes, mAP@0.25 / 0.5), thesis 7.4.3 baseline:
# 2048 pre-encoder points, Full self-attention in the 3-layer encoder. AdamW lr 5e-4, wd 0.1, cosine over
# 1080 epochs with a 9-epoch warm-up, gradient clipping at 0.1, as in the 3DETR paper.
_base_ = ['../_base_/models/3detr.py', '../_base_/datasets/scannet_det.py', '../_base_/default_runtime.py']
optimizer = dict(type='AdamW', lr=5e-4, weight_decay=0.1)
scheduler = [dict(type='LinearWarmup', start_factor=0.01, end=9), dict(type='CosineAnnealing', eta_min_ratio=0.01)]
train_cfg = dict(by_epoch=True, max_epochs=1080, val_interval=10)
grad_clip = dict(max_norm=0.1)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=10, save_best='auto'))
