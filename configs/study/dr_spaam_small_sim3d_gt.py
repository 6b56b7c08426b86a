# A CPU-sized DR-SPAAM (narrow blocks, 32-point cutouts, 3 scans) trained on the annotations of 80 cached
# frames of the synthetic paired world: the 2D detector of the synthetic 2D-vs-3D study.
_base_ = ['../_base_/default_runtime.py']
model = dict(type='DRSPAAM', window=17, alpha=0.5, embed_channels=16, num_frames=3, grad_frames=1,
             channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (64, 32)), cutout=dict(num_points=32),
             dropout=0.2, train_crop=64, crop_person_prob=0.8, pos_radius=0.4,
             postprocess=dict(type='nms', radius=0.5, score_thresh=0.05))
sim = dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=40, label_every=2, num_scans=3)
train_dataloader = dict(batch_size=8, num_workers=0, shuffle=True,
                        dataset=dict(type='CachedDataset', dataset=dict(sim, split='train', num_samples=80, seed=0)))
val_dataloader = dict(batch_size=8, num_workers=0, shuffle=False,
                      dataset=dict(type='CachedDataset', dataset=dict(sim, split='val', num_samples=40, seed=0,
                                                                      label_filter='visible')))
val_evaluator = dict(type='DistanceAP', radii=(0.3, 0.5))
optimizer = dict(type='Adam', lr=2e-3)
scheduler = dict(type='ExponentialDecay', final_lr=1e-5)
train_cfg = dict(by_epoch=False, max_iters=200, val_interval=200)
default_hooks = dict(logger=dict(type='LoggerHook', interval=20),
                     checkpoint=dict(type='CheckpointHook', interval=200, save_best=None))
