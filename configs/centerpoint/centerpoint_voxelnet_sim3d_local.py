_base_ = './centerpoint_voxelnet_sim3d_gha.py'
model = dict(backbone=dict(middle_encoder=dict(attention=dict(attention=dict(_delete_=True, type='Local')))))
