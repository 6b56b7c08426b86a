# Point GHA (k = 6) with 3DETR-m's intermediate pooling: one encoder layer on 2048 points, a set
# abstraction down to 1024 points (radius 0.4 m, 32 neighbours), then the remaining two layers.
_base_ = './3detr_simrooms_gha.py'
model = dict(encoder_pooling=dict(num_points=1024, radius=0.4, num_samples=32))
