# 3DETR-m at CPU size: 3detr_simrooms_cpu.py with distance-masked Full attention and the intermediate
# pooling after the first encoder layer (512 -> 256 points, radius 0.4 m, 32 neighbours).
_base_ = './3detr_simrooms_cpu.py'
model = dict(encoder=dict(attention=dict(type='Full', mask_radius=[0.16, 0.64, 1.44])),
             encoder_pooling=dict(num_points=256, radius=0.4, num_samples=32))
