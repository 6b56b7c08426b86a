# drow_small_sim3d_pseudo.py with the partially Huberized cross-entropy (eq. 5.1, tau = 5).
_base_ = './drow_small_sim3d_pseudo.py'
model = dict(cls_loss=dict(type='PartiallyHuberizedBCE', tau=5.0))
