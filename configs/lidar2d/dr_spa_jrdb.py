# Ablation DR-SPA on JRDB: no auto-regression (thesis table 4.1).
_base_ = './dr_spaam_jrdb.py'
model = dict(auto_regressive=False)
