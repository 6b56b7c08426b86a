# 3DETR on SimRooms sized for a 2-core CPU (a background run of a few hours). Against 3detr_simrooms.py:
# rooms of 10k points instead of 40k, set abstraction to 512 points (64-128-128 channels), a 3-layer
# encoder and a 4-layer decoder of 128 channels (FFN 128) with 64 queries, batch 4, and 6000 iterations
# of linear warm-up + cosine AdamW (lr 5e-4) instead of 200 epochs.
_base_ = './3detr_simrooms.py'
simrooms_common = dict(type='SimRooms', num_points=10000, color_scale=1.0)
model = dict(num_points=512, sa_channels=(64, 128, 128), encoder=dict(channels=128, ffn_channels=128),
             head=dict(num_queries=64, channels=128, ffn_channels=128, num_layers=4))
scheduler = [dict(type='LinearWarmup', start_factor=0.01, end=300), dict(type='CosineAnnealing', eta_min_ratio=0.01)]
train_cfg = dict(_delete_=True, by_epoch=False, max_iters=6000, val_interval=500)
default_hooks = dict(logger=dict(type='LoggerHook', interval=25),
                     checkpoint=dict(type='CheckpointHook', interval=500, save_best='auto'))
