# Ablation DR-AM on JRDB: no spatial attention (thesis table 4.1).
_base_ = './dr_spaam_jrdb.py'
model = dict(spatial_attention=False)
