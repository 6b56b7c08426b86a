# CenterPoint / SECOND recipe: AdamW with a one-cycle LR (and inverse beta1 cycle), 20 epochs.
optimizer = dict(type='AdamW', lr=1e-3, weight_decay=0.01)
scheduler = dict(type='OneCycleLR', pct_start=0.4, div_factor=10.0, final_div_factor=1e4)
train_cfg = dict(by_epoch=True, max_epochs=20, val_interval=5)
grad_clip = dict(max_norm=35.0)
