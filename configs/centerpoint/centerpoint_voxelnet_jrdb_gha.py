# + GHA at the end of the sparse encoder (L = 4, c = 128, c_f = 256, 8 heads).
_base_ = './centerpoint_voxelnet_jrdb.py'
model = dict(backbone=dict(middle_encoder=dict(attention=dict(
    type='AttentionBlock', attention=dict(type='GHA'), channels=128, ffn_channels=256, num_layers=4, num_heads=8,
    attn_dropout=0.1, ffn_dropout=0.3, pos_embed=dict(type='FourierRelative')))))
