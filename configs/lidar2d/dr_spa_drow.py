# Ablation DR-SPA on DROW: no auto-regression (thesis table 4.1).
_base_ = './dr_spaam_drow.py'
model = dict(auto_regressive=False)
