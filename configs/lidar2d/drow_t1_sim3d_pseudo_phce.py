# DROW (T = 1) on synthetic pseudo-labels with PHCE: the detector tools/finetune_online.py adapts by default.
_base_ = './dr_spaam_sim3d_pseudo_phce.py'
model = dict(_delete_=True, type='DROW', num_frames=1, cutout=dict(width=1.0, depth=1.0, num_points=56, mode='area',
             max_range=29.96), channels=((64, 64, 128), (128, 128, 256), (256, 256, 512), (256, 128)), dropout=0.5,
             pos_radius=0.4, train_crop=64, crop_person_prob=0.8, postprocess=dict(type='nms', radius=0.5, score_thresh=0.05),
             cls_loss=dict(type='PartiallyHuberizedBCE', tau=5.0))
train_dataloader = dict(dataset=dict(dataset=dict(num_scans=1)))
val_dataloader = dict(dataset=dict(num_scans=1))
test_dataloader = dict(dataset=dict(num_scans=1))
