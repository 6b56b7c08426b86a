# CenterPoint + VoxelNet on JRDB persons (thesis ch. 6): the fine-grained grid 0.05 x 0.05 x 0.2 m over
# [-25.6, 25.6] m x [-2, 8] m, both Velodynes merged (x, y, z, intensity), one class, circle NMS.
_base_ = ['../_base_/models/centerpoint_voxelnet.py', '../_base_/datasets/jrdb_3d.py',
          '../_base_/schedules/cyclic_20e.py', '../_base_/default_runtime.py']
point_cloud_range = [-25.6, -25.6, -2.0, 25.6, 25.6, 8.0]
model = dict(
    class_names=['pedestrian'],
    backbone=dict(in_channels=4, voxel_size=[0.05, 0.05, 0.2], point_cloud_range=point_cloud_range),
    head=dict(tasks=None, with_velocity=False, code_weights=[1.0] * 8,
              test_cfg=dict(_delete_=True, max_per_task=300, score_threshold=0.1, nms_type='circle', nms_radius=0.4,
                            post_max_size=200, post_center_range=[-30.0, -30.0, -5.0, 30.0, 30.0, 10.0])))
