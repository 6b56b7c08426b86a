# The thesis's attention block for MinkUNet (7.4.1): Global Hierarchical Attention, L = 6 layers, c = 256,
# c_f = 128, 8 heads, relative Fourier positions, after the decoder's 2x-stride stage (5 cm voxels; a
# 2 cm config sets attention_stride=4), with AdamW lr 1e-3, wd 0.05. Added to a MinkUNet config as a base:
#   _base_ = ['./minkunet18_simrooms_5cm.py', '../_base_/attention/minkunet_gha.py']
model = dict(backbone=dict(
    attention=dict(type='AttentionBlock', attention=dict(type='GHA'), channels=256, ffn_channels=128,
                   num_layers=6, num_heads=8, attn_dropout=0.1, ffn_dropout=0.3,
                   pos_embed=dict(type='FourierRelative')),
    attention_stride=2))
optimizer = dict(lr=1e-3, weight_decay=0.05)
