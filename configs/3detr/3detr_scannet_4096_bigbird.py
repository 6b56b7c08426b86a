# Ablation: BigBird attention (local kNN + global + random tokens).
_base_ = './3detr_scannet_4096.py'
model = dict(encoder=dict(attention=dict(_delete_=True, type='BigBird')))
