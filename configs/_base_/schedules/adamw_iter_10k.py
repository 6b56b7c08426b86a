# Iteration-based loop: AdamW, cosine decay over 10k iterations, validation and checkpoints every 1k.
optimizer = dict(type='AdamW', lr=1e-3, weight_decay=0.01)
scheduler = [dict(type='LinearWarmup', start_factor=0.01, end=200), dict(type='CosineAnnealing', eta_min_ratio=0.01)]
train_cfg = dict(by_epoch=False, max_iters=10000, val_interval=1000)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=1000, save_best='auto'))
grad_clip = dict(max_norm=35.0)
