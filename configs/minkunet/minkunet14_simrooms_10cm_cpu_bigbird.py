# minkunet14_simrooms_10cm_cpu_gha.py with BigBird attention instead of GHA (same block, place and schedule).
_base_ = './minkunet14_simrooms_10cm_cpu_gha.py'

model = dict(backbone=dict(attention=dict(attention=dict(type='BigBird'))))
