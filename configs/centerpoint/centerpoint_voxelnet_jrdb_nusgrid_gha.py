_base_ = './centerpoint_voxelnet_jrdb_nusgrid.py'
model = dict(backbone=dict(middle_encoder=dict(attention=dict(
    type='AttentionBlock', attention=dict(type='GHA'), channels=128, ffn_channels=256, num_layers=4, num_heads=8,
    attn_dropout=0.1, ffn_dropout=0.3, pos_embed=dict(type='FourierRelative')))))
