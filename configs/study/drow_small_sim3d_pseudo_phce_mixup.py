# drow_small_sim3d_pseudo.py with PHCE (tau = 5) and mixup (eq. 5.2, w = 0.7, alpha = 0.2).
_base_ = './drow_small_sim3d_pseudo.py'
model = dict(cls_loss=dict(type='MixupClassification', weight=0.7, alpha=0.2,
                           base_loss=dict(type='PartiallyHuberizedBCE', tau=5.0)))
