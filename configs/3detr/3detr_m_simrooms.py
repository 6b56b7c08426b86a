# 3DETR-m on the synthetic rooms: distance-masked Full attention + intermediate pooling (see 3detr_m_scannet.py).
_base_ = './3detr_simrooms.py'
model = dict(encoder=dict(attention=dict(type='Full', mask_radius=[0.16, 0.64, 1.44])),
             encoder_pooling=dict(num_points=1024, radius=0.4, num_samples=32))
