# DR-SPAAM on JRDB pseudo-labels with PHCE (tau = 5) and mixup (w = 0.7, alpha = 0.2), table 5.5.
_base_ = './dr_spaam_jrdb_pseudo.py'
model = dict(cls_loss=dict(type='MixupClassification', weight=0.7, alpha=0.2,
                           base_loss=dict(type='PartiallyHuberizedBCE', tau=5.0)))
