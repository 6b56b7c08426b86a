# Ablation: local kNN attention only (k = 16 neighbours), no hierarchy.
_base_ = './3detr_scannet.py'
model = dict(encoder=dict(attention=dict(_delete_=True, type='Local', k=16)))
