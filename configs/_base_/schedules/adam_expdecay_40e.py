# DROW / DR-SPAAM recipe: Adam at 1e-3, exponential decay to 1e-6 over 40 epochs.
optimizer = dict(type='Adam', lr=1e-3)
scheduler = dict(type='ExponentialDecay', final_lr=1e-6)
train_cfg = dict(by_epoch=True, max_epochs=40, val_interval=5)
grad_clip = None
