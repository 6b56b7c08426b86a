# CenterPoint + VoxelNet on nuScenes (10 classes, keyframe + 9 sweeps: x, y, z, intensity, time lag),
# grid 0.1 x 0.1 x 0.2 m over +-51.2 m x [-5, 3] m (thesis 7.4.2 baseline), 20 epochs one-cycle AdamW.
_base_ = ['../_base_/models/centerpoint_voxelnet.py', '../_base_/datasets/nuscenes_10sweeps.py',
          '../_base_/schedules/cyclic_20e.py', '../_base_/default_runtime.py']
model = dict(backbone=dict(in_channels=5, voxel_size=[0.1, 0.1, 0.2],
                           point_cloud_range=[-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]))
