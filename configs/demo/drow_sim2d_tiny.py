# A seconds-long DROW person detector (the getting-started example; `make demo` trains
# configs/lidar2d/dr_spaam_rt_sim2d.py instead): a small DROW trained on synthetic 2D laser scans (Sim2DLaser, DROW
# preset: 450 beams over 224.5 deg), evaluated with distance AP (a detection within 0.3 / 0.5 m of a
# person is a true positive). Small channels, few scans and cropped training scans keep it short on a
# CPU; it is a real (if brief) training run, not a tuned model: see configs/lidar2d for those.
_base_ = ['../_base_/default_runtime.py']

sim = dict(type='Sim2DLaser', preset='drow', seq_len=50, label_every=1, num_scans=1, label_filter='visible',
           min_points=5, visible_radius=0.5)
train_dataloader = dict(batch_size=4, num_workers=0, shuffle=True,
                        dataset=dict(**sim, split='train', num_samples=64, seed=0))
val_dataloader = dict(batch_size=8, num_workers=0, shuffle=False,
                      dataset=dict(**sim, split='val', num_samples=32, seed=0))
val_evaluator = dict(type='DistanceAP', radii=(0.3, 0.5))

model = dict(type='DROW', num_frames=1, channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (64, 32)),
             cutout=dict(num_points=48), dropout=0.2, stride=1, train_crop=64)

optimizer = dict(type='Adam', lr=2e-3)
scheduler = dict(type='ExponentialDecay', final_factor=0.05)
train_cfg = dict(by_epoch=True, max_epochs=2, val_interval=2)
default_hooks = dict(logger=dict(type='LoggerHook', interval=4),
                     checkpoint=dict(type='CheckpointHook', interval=1, save_best='auto'))
work_dir = 'work_dirs/demo'
