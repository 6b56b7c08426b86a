# SGD with momentum, LR x0.1 at epochs 24 and 33 of 36, 500-iteration warm-up.
optimizer = dict(type='SGD', lr=0.02, momentum=0.9, weight_decay=1e-4)
scheduler = [dict(type='LinearWarmup', start_factor=0.001, end=500, by_epoch=False),
             dict(type='StepLR', milestones=[24, 33], gamma=0.1)]
train_cfg = dict(by_epoch=True, max_epochs=36, val_interval=4)
grad_clip = dict(max_norm=35.0)
