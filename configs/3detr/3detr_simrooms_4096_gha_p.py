# Point GHA (k = 6) with 3DETR-m's intermediate pooling: one encoder layer on 4096 points, a set
# abstraction down to 2048 points (radius 0.4 m, 32 neighbours), then the remaining two layers.
_base_ = './3detr_simrooms_4096_gha.py'
model = dict(encoder_pooling=dict(num_points=2048, radius=0.4, num_samples=32))
