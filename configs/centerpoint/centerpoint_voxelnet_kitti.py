# CenterPoint + VoxelNet on KITTI (Car / Pedestrian / Cyclist, LiDAR x, y, z, reflectance),
# SECOND's grid 0.05 x 0.05 x 0.1 m over [0, 70.4] x [-40, 40] x [-3, 1] m, one task per class, rotated NMS.
_base_ = ['../_base_/models/centerpoint_voxelnet.py', '../_base_/datasets/kitti_3d_3class.py',
          '../_base_/schedules/cyclic_20e.py', '../_base_/default_runtime.py']
model = dict(
    class_names=['Car', 'Pedestrian', 'Cyclist'],
    backbone=dict(in_channels=4, voxel_size=[0.05, 0.05, 0.1], point_cloud_range=[0.0, -40.0, -3.0, 70.4, 40.0, 1.0]),
    head=dict(tasks=[['Car'], ['Pedestrian'], ['Cyclist']], with_velocity=False, code_weights=[1.0] * 8,
              test_cfg=dict(_delete_=True, max_per_task=500, score_threshold=0.1, nms_type='rotate',
                            nms_iou_threshold=0.1, post_max_size=83,
                            post_center_range=[-10.0, -50.0, -10.0, 80.4, 50.0, 10.0])))
