# MinkUNet recipe of thesis table 7.1: AdamW lr 1e-2, weight decay 0.01, one-cycle LR, 600 epochs,
# validation and a checkpoint (keeping the best) every 10 epochs.
optimizer = dict(type='AdamW', lr=1e-2, weight_decay=0.01)
scheduler = dict(type='OneCycleLR', pct_start=0.1, div_factor=25.0, final_div_factor=1e3, cycle_momentum=False)
train_cfg = dict(by_epoch=True, max_epochs=600, val_interval=10)
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=10, save_best='auto'))
