# JRDB with the nuScenes grid instead (0.1 x 0.1 x 0.2 m over +-51.2 m x [-5, 3] m), the thesis's second setting.
_base_ = './centerpoint_voxelnet_jrdb.py'
point_cloud_range = [-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]
model = dict(backbone=dict(voxel_size=[0.1, 0.1, 0.2], point_cloud_range=point_cloud_range),
             head=dict(test_cfg=dict(post_center_range=[-61.2, -61.2, -10.0, 61.2, 61.2, 10.0])))
