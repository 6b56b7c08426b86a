# + GHA at the end of the sparse encoder (the KITTI setting of the thesis: L = 4, c = 64, c_f = 128, 4 heads).
_base_ = './centerpoint_voxelnet_kitti.py'
model = dict(backbone=dict(middle_encoder=dict(attention=dict(
    type='AttentionBlock', attention=dict(type='GHA'), channels=64, ffn_channels=128, num_layers=4, num_heads=4,
    attn_dropout=0.1, ffn_dropout=0.3, pos_embed=dict(type='FourierRelative')))))
