# DR-SPAAM (W = 17 for the 1091-beam 360 deg laser, as the thesis uses on JRDB) trained on pseudo-labels
# from the paired synthetic world (Sim3DLidar, JRDB-like preset): the camera's noisy person detector
# labels the 2D laser (thesis 5.3), PseudoLabelDataset turns the labels into per-beam targets (5.4.1:
# positives < 0.4 m, negatives = background, regression < 0.8 m, >= 5 points). Plain BCE here; see the
# _phce / _mixup / _phce_mixup variants for the robust losses (5.4.2). Evaluated against annotations.
_base_ = ['../_base_/default_runtime.py', './_base_/dr_spaam_model.py', '../_base_/default_runtime.py']
model = dict(window=17, num_frames=5, grad_frames=3, train_crop=64, crop_person_prob=0.8, cls_loss=None)
sim = dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=50, label_every=2, num_scans=5)
train_dataloader = dict(batch_size=4, num_workers=0, shuffle=True,
                        dataset=dict(type='PseudoLabelDataset', source='detections', cache=False,
                                     pseudo_label=dict(score_thresh=0.75, max_aspect_ratio=0.45, max_overlap=0.4),
                                     pos_radius=0.4, reg_radius=0.8, min_points=5,
                                     dataset=dict(sim, split='train', num_samples=500, seed=0)))
val_dataloader = dict(batch_size=4, num_workers=0, shuffle=False,
                      dataset=dict(sim, split='val', num_samples=100, seed=0, label_filter='visible'))
test_dataloader = dict(batch_size=4, num_workers=0, shuffle=False,
                       dataset=dict(sim, split='test', num_samples=200, seed=0, label_filter='visible'))
val_evaluator = dict(type='DistanceAP', radii=(0.3, 0.5))
test_evaluator = val_evaluator
# Thesis 5.5.3: Adam 1e-3 decayed exponentially to 1e-6 (shortened for the synthetic default).
optimizer = dict(type='Adam', lr=1e-3)
scheduler = dict(type='ExponentialDecay', final_lr=1e-6)
train_cfg = dict(by_epoch=False, max_iters=2000, val_interval=500)
default_hooks = dict(logger=dict(type='LoggerHook', interval=50),
                     checkpoint=dict(type='CheckpointHook', interval=500, save_best='auto'))
