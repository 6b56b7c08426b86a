# Ablation DR-SPA: spatial attention to the previous scan only, no auto-regression (thesis table 4.1).
_base_ = './dr_spaam_sim2d.py'
model = dict(auto_regressive=False)
