# minkunet14_simrooms_10cm_cpu.py + a Global Hierarchical Attention block at the thesis position (after the
# decoder's 2x-stride stage, thesis 7.4.1), sized for the CPU: L = 2 layers, c = 64 (the stage width),
# c_f = 128, 4 heads (thesis: L = 6, c = 256, c_f = 128, 8 heads). Backbone and schedule are the
# no-attention config's, so the four variants differ only in the attention.
_base_ = './minkunet14_simrooms_10cm_cpu.py'

model = dict(backbone=dict(
    attention=dict(type='AttentionBlock', attention=dict(type='GHA'), channels=64, ffn_channels=128,
                   num_layers=2, num_heads=4, attn_dropout=0.1, ffn_dropout=0.3,
                   pos_embed=dict(type='FourierRelative')),
    attention_stride=2))
