# DR-SPAAM on synthetic pseudo-labels with the partially Huberized cross-entropy (thesis eq. 5.1, tau = 5).
_base_ = './dr_spaam_sim3d_pseudo.py'
model = dict(cls_loss=dict(type='PartiallyHuberizedBCE', tau=5.0))
