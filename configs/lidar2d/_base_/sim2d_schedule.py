# Short CPU schedule for the synthetic default: Adam 1e-3 decayed exponentially to 1e-5 over
# max_iters iterations of batch 8. Training samples compute a 64-beam crop of centres (cutouts read
# the full scan), which is exact for DROW and exact away from the crop ends for SPAAM.
optimizer = dict(type='Adam', lr=1e-3)
scheduler = dict(type='ExponentialDecay', final_lr=1e-5)
train_cfg = dict(by_epoch=False, max_iters=1500, val_interval=1500)
default_hooks = dict(logger=dict(type='LoggerHook', interval=50),
                     checkpoint=dict(type='CheckpointHook', interval=1500, save_best='auto'))
model = dict(train_crop=64, crop_person_prob=0.5)
