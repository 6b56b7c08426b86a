# Short CPU schedule for the synthetic default: Adam 1e-3 decayed exponentially to 1e-5 over
# 600 iterations of batch 8. Each training sample computes a 32-beam crop of centre beams (cutouts
# read the full scan), which is exact for DROW and exact away from the crop ends for SPAAM.
optimizer = dict(type='Adam', lr=1e-3)
scheduler = dict(type='ExponentialDecay', final_lr=1e-5)
train_cfg = dict(by_epoch=False, max_iters=600, val_interval=600)
default_hooks = dict(logger=dict(type='LoggerHook', interval=50),
                     checkpoint=dict(type='CheckpointHook', interval=200, save_best='auto'))
# Dropout 0.1 instead of DROW's 0.5 (thesis: 40 epochs of 17k scans): with 0.5 this short schedule
# underfits badly and, since the dropout sits right before the temporal fusion, it also feeds SPAAM's
# similarity with independently masked features (see docs/benchmarks.md, "2D laser: reading the
# Sim2DLaser table", design note).
model = dict(train_crop=32, crop_person_prob=0.5, dropout=0.1)
