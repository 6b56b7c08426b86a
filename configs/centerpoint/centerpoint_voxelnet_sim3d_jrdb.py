# The synthetic JRDB-like world (robot with two 16-beam LiDARs, persons only) on the thesis's JRDB grid
# 0.05 x 0.05 x 0.2 m over [-25.6, 25.6] m x [-2, 8] m.
_base_ = ['../_base_/models/centerpoint_voxelnet.py', '../_base_/datasets/sim3d_jrdb.py',
          '../_base_/schedules/cyclic_20e.py', '../_base_/default_runtime.py']
model = dict(
    class_names=['pedestrian'],
    backbone=dict(in_channels=4, voxel_size=[0.05, 0.05, 0.2], point_cloud_range=[-25.6, -25.6, -2.0, 25.6, 25.6, 8.0]),
    head=dict(tasks=None, with_velocity=False, code_weights=[1.0] * 8,
              test_cfg=dict(_delete_=True, max_per_task=300, score_threshold=0.1, nms_type='circle', nms_radius=0.4,
                            post_max_size=200)))
val_evaluator = dict(type='BoxAP', class_names=['pedestrian'], iou_thresholds=[0.3, 0.5], iou_type='bev')
test_evaluator = val_evaluator
