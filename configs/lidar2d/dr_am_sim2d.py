# Ablation DR-AM: auto-regressive template without spatial attention (thesis table 4.1).
_base_ = './dr_spaam_sim2d.py'
model = dict(spatial_attention=False)
