# 3DETR / MinkUNet-style recipe: AdamW, linear warm-up for 5 epochs then cosine decay to 1% over 100 epochs.
optimizer = dict(type='AdamW', lr=1e-3, weight_decay=0.01)
scheduler = [dict(type='LinearWarmup', start_factor=0.01, end=5), dict(type='CosineAnnealing', eta_min_ratio=0.01)]
train_cfg = dict(by_epoch=True, max_epochs=100, val_interval=10)
grad_clip = dict(max_norm=10.0)
