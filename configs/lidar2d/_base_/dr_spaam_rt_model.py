# dr_spaam_rt: the real-time DR-SPAAM preset for robots (CPU). Same cutouts and SPAAM as DR-SPAAM, with
# a half-width network (32-32-64, 64-64-128, 128-128-256, 128-64; ~1/4 of the thesis FLOPs, 5.1 GFLOP
# per 450-beam scan) and centre beams at least 0.5 deg apart (DROW 450 beams: all; JRDB 1091: every 2nd).
# On Sim2DLaser it scores 0.7 AP_0.5 above the thesis width; the quarter width (16-16-32, 32-32-64,
# 64-64-128, 64-32; 1.3 GFLOP) 0.5 below, 1.8 on its worst seed (3 seeds; see docs/benchmarks.md).
_base_ = './dr_spaam_model.py'
model = dict(
    channels=((32, 32, 64), (64, 64, 128), (128, 128, 256), (128, 64)),
    embed_channels=32,
    min_spacing_deg=0.5,
)
