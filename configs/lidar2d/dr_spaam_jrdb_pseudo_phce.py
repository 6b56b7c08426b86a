# DR-SPAAM on JRDB pseudo-labels with the partially Huberized cross-entropy (tau = 5), table 5.5.
_base_ = './dr_spaam_jrdb_pseudo.py'
model = dict(cls_loss=dict(type='PartiallyHuberizedBCE', tau=5.0))
