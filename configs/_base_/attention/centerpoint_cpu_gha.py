# The GHA block of the CPU-sized CenterPoint configs, at the end of the sparse encoder (thesis 7.4.2):
# L = 2 layers, c = 64 (the stage width), c_f = 128, 4 heads (thesis config: L = 4, c = 128, c_f = 256,
# 8 heads). Used as the last base of a `*_cpu_gha.py` config:
#   _base_ = ['./centerpoint_voxelnet_sim3d_cpu.py', '../_base_/attention/centerpoint_cpu_gha.py']
model = dict(backbone=dict(middle_encoder=dict(attention=dict(
    type='AttentionBlock', attention=dict(type='GHA'), channels=64, ffn_channels=128, num_layers=2, num_heads=4,
    attn_dropout=0.1, ffn_dropout=0.3, pos_embed=dict(type='FourierRelative')))))
