# 3DETR-m on ScanNet: Full self-attention with 3DETR-m's distance masking (each encoder layer attends
# only within 0.16 / 0.64 / 1.44 m) and its intermediate pooling to 1024 points after the first layer.
_base_ = './3detr_scannet.py'
model = dict(encoder=dict(attention=dict(type='Full', mask_radius=[0.16, 0.64, 1.44])),
             encoder_pooling=dict(num_points=1024, radius=0.4, num_samples=32))
