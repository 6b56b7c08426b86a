# 4096 pre-encoder points instead of 2048 (the thesis's larger-input setting, where attention cost matters).
_base_ = './3detr_scannet.py'
model = dict(num_points=4096)
