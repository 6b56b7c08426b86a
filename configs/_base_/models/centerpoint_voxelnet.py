# CenterPoint with the VoxelNet backbone (MMDetection3D's CenterPoint-nuScenes 0.1 m layout, taken from
# second_voxelnet.py so the two never drift apart) and the class-grouped CenterHead: 6 tasks, velocity,
# circle NMS. Dataset configs override class_names / tasks / the grid.
import os.path as _osp

from lidar3d.config import Config as _Config

model = dict(
    type='CenterPoint',
    class_names=['car', 'truck', 'construction_vehicle', 'bus', 'trailer', 'barrier', 'motorcycle', 'bicycle',
                 'pedestrian', 'traffic_cone'],
    backbone=_Config.fromfile(_osp.join(_osp.dirname(_osp.abspath(__file__)), 'second_voxelnet.py')).to_dict()[
        'voxelnet_backbone'],
    head=dict(
        type='CenterHead',
        tasks=[['car'], ['truck', 'construction_vehicle'], ['bus', 'trailer'], ['barrier'],
               ['motorcycle', 'bicycle'], ['pedestrian', 'traffic_cone']],
        with_velocity=True, share_channels=64, head_channels=64, num_head_convs=2,
        gaussian_overlap=0.1, min_radius=2, bbox_weight=0.25,
        code_weights=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2, 0.2],
        loss_heatmap=dict(type='GaussianFocalLoss'), loss_bbox=dict(type='L1Loss'),
        # CenterPoint's circle-NMS min_radius [4, 12, 10, 1, 0.85, 0.175] is a squared distance; these
        # are the same thresholds as plain distances in metres.
        test_cfg=dict(max_per_task=500, score_threshold=0.1, nms_type='circle',
                      nms_radius=[2.0, 3.46, 3.16, 1.0, 0.92, 0.42], post_max_size=83,
                      post_center_range=[-61.2, -61.2, -10.0, 61.2, 61.2, 10.0])),
)
