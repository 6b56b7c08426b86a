# DR-SPAAM on synthetic pseudo-labels with mixup on the classification branch (thesis eq. 5.2: w = 0.7,
# alpha = 0.2; the mixed term mixes cutouts across the batch). The runner back-propagates l1 + l2 in one
# pass (same gradient as eq. 5.2's split; tools/finetune_online.py uses the memory-saving split).
_base_ = './dr_spaam_sim3d_pseudo.py'
model = dict(cls_loss=dict(type='MixupClassification', weight=0.7, alpha=0.2))
