# centerpoint_voxelnet_sim3d_cpu.py with a BEV map at stride 4 (0.4 m cells) instead of 8 (0.8 m): the
# sparse encoder keeps two stride-2 stages (16-32-64) instead of three. It tests whether the pedestrians'
# AP@0.5 is bound by where their boxes are placed on the coarser map; the dense part has 4x the cells,
# and a training step took 2.8x the stride-8 row's in the zoo runs (116 against 42 train min).
_base_ = './centerpoint_voxelnet_sim3d_cpu.py'
model = dict(backbone=dict(middle_encoder=dict(encoder_channels=((16,), (32, 32), (64, 64)),
                                               encoder_paddings=((1,), (1, 1), (1, 1)))))
