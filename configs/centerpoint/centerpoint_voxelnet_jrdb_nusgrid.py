# JRDB with the nuScenes grid instead (0.1 x 0.1 x 0.2 m over +-51.2 m x [-5, 3] m), the thesis's second setting.
_base_ = './centerpoint_voxelnet_jrdb.py'
point_cloud_range = [-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]
model = dict(backbone=dict(voxel_size=[0.1, 0.1, 0.2], point_cloud_range=point_cloud_range),
             head=dict(test_cfg=dict(post_center_range=[-61.2, -61.2, -10.0, 61.2, 61.2, 10.0])))
train_pipeline = [
    dict(type='GlobalRotScaleTrans', rot_range=[-3.14159265, 3.14159265], scale_ratio_range=[0.95, 1.05], seed=0),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, seed=0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='PointShuffle', seed=0),
]
test_pipeline = [dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range)]
train_dataloader = dict(dataset=dict(pipeline=train_pipeline))
val_dataloader = dict(dataset=dict(pipeline=test_pipeline))
test_dataloader = dict(dataset=dict(pipeline=test_pipeline))
