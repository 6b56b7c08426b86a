# minkunet_gha.py with Local attention (3x3x3 windows) instead of GHA: the same block, place and optimiser.
_base_ = './minkunet_gha.py'
model = dict(backbone=dict(attention=dict(attention=dict(type='Local'))))
