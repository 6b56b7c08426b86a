# dr_spaam_rt: the real-time DR-SPAAM preset for robots (CPU). Same cutouts and SPAAM as DR-SPAAM, with
# a quarter-width network (16-16-32, 32-32-64, 64-64-128, 64-32; ~1/16 of the thesis FLOPs) and
# centre beams at least 0.5 deg apart (DROW 450 beams: all; JRDB 1091: every 2nd).
_base_ = './dr_spaam_model.py'
model = dict(
    channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (64, 32)),
    embed_channels=32,
    min_spacing_deg=0.5,
)
