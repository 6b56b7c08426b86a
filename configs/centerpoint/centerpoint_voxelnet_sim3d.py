# CenterPoint + VoxelNet on the synthetic 3D world (Sim3DLidar, nuScenes-like 32-beam preset: car /
# pedestrian / cyclist, x, y, z, intensity), nuScenes grid 0.1 x 0.1 x 0.2 m over +-51.2 m x [-5, 3] m.
# Trains and evaluates with no download; BEV AP at IoU 0.5 / 0.7.
_base_ = ['../_base_/models/centerpoint_voxelnet.py', '../_base_/datasets/sim3d_nuscenes.py',
          '../_base_/schedules/cyclic_20e.py', '../_base_/default_runtime.py']
model = dict(
    class_names=['car', 'pedestrian', 'cyclist'],
    backbone=dict(in_channels=4, voxel_size=[0.1, 0.1, 0.2], point_cloud_range=[-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]),
    head=dict(tasks=[['car'], ['pedestrian'], ['cyclist']], with_velocity=False, code_weights=[1.0] * 8,
              test_cfg=dict(nms_radius=[2.0, 0.42, 0.92])))
val_evaluator = dict(type='BoxAP', class_names=['car', 'pedestrian', 'cyclist'], iou_thresholds=[0.5, 0.7], iou_type='bev')
test_evaluator = val_evaluator
