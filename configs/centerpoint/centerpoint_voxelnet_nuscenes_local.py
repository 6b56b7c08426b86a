# Ablation: the same block with local (3x3x3 window) attention only.
_base_ = './centerpoint_voxelnet_nuscenes_gha.py'
model = dict(backbone=dict(middle_encoder=dict(attention=dict(attention=dict(_delete_=True, type='Local')))))
