# Ablation DR-AM on DROW: no spatial attention (thesis table 4.1).
_base_ = './dr_spaam_drow.py'
model = dict(spatial_attention=False)
