# The CPU-sized CenterPoint recipe: AdamW lr 2e-3, wd 0.01, one-cycle LR over 1200 iterations (30 % warm-up),
# gradient clipping at 35, validation and a checkpoint (keeping the best) every 200 iterations. As the
# last base it replaces the epoch schedule of the full-size config it follows.
optimizer = dict(type='AdamW', lr=2e-3, weight_decay=0.01)
scheduler = dict(_delete_=True, type='OneCycleLR', pct_start=0.3, div_factor=10.0, final_div_factor=100.0)
train_cfg = dict(_delete_=True, by_epoch=False, max_iters=1200, val_interval=200)
grad_clip = dict(max_norm=35.0)
default_hooks = dict(logger=dict(type='LoggerHook', interval=25),
                     checkpoint=dict(type='CheckpointHook', interval=200, save_best='auto'))
