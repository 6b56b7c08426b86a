# CenterPoint on Sim3DLidar nuScenes-like (car / pedestrian / cyclist), sized to train to a plateau on a
# 2-core CPU. Against centerpoint_voxelnet_sim3d.py: +-25.6 m x [-3, 1] m instead of +-51.2 m x [-5, 3] m
# (same 0.1 x 0.1 x 0.2 m voxels, BEV stride 8), a sparse encoder of 16-32-64-64 channels, SECOND 64 / 128
# with one block per stage, FPN 64 + 64, head convs of 32 channels, 300 cached training frames, batch 4,
# and 1200 iterations of OneCycle AdamW instead of 20 epochs.
_base_ = ['./centerpoint_voxelnet_sim3d.py', '../_base_/schedules/onecycle_1200i.py']

pc_range = [-25.6, -25.6, -3.0, 25.6, 25.6, 1.0]
model = dict(
    backbone=dict(
        point_cloud_range=pc_range,
        middle_encoder=dict(base_channels=16, output_channels=64,
                            encoder_channels=((16,), (32, 32), (64, 64), (64, 64)),
                            encoder_paddings=((1,), (1, 1), (1, 1), (1, 1))),
        backbone=dict(out_channels=(64, 128), layer_nums=(1, 1), layer_strides=(1, 2)),
        neck=dict(out_channels=(64, 64), upsample_strides=(1, 2))),
    head=dict(share_channels=64, head_channels=32,
              test_cfg=dict(post_center_range=[-30.0, -30.0, -10.0, 30.0, 30.0, 10.0])))
train_dataloader = dict(batch_size=4, dataset=dict(
    _delete_=True, type='CachedDataset', drop_keys=('pts_semantic_mask', 'pts_instance_mask', 'scans'),
    dataset=dict(type='Sim3DLidar', preset='nuscenes', classes=['car', 'pedestrian', 'cyclist'], seq_len=50,
                 label_every=5, num_scans=1, min_box_points=1, max_box_range=25.6, split='train',
                 num_samples=300, seed=0)))
val_dataloader = dict(dataset=dict(max_box_range=25.6))
test_dataloader = dict(dataset=dict(max_box_range=25.6))
