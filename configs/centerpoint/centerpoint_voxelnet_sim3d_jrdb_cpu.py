# CenterPoint on Sim3DLidar JRDB-like (persons), sized to train to a plateau on a 2-core CPU. Against
# centerpoint_voxelnet_sim3d_jrdb.py: +-12.8 m x [-2, 2] m with 0.08 x 0.08 x 0.2 m voxels instead of
# +-25.6 m x [-2, 8] m at 0.05 m, a sparse encoder of 16-32-64 channels with two stride-2 stages (BEV
# stride 4: 0.32 m cells), SECOND 64 / 128 with one block per stage, FPN 64 + 64, head convs of 32
# channels, 300 cached training frames, batch 4, and 1200 iterations of OneCycle AdamW instead of 20
# epochs. Evaluated with the JRDB metric (AP_box / AP_BEV / AP_centroid, persons with >= 10 points).
_base_ = ['./centerpoint_voxelnet_sim3d_jrdb.py', '../_base_/schedules/onecycle_1200i.py']

pc_range = [-12.8, -12.8, -2.0, 12.8, 12.8, 2.0]
model = dict(
    backbone=dict(
        voxel_size=[0.08, 0.08, 0.2], point_cloud_range=pc_range,
        middle_encoder=dict(base_channels=16, output_channels=64,
                            encoder_channels=((16,), (32, 32), (64, 64)),
                            encoder_paddings=((1,), (1, 1), (1, 1))),
        backbone=dict(out_channels=(64, 128), layer_nums=(1, 1), layer_strides=(1, 2)),
        neck=dict(out_channels=(64, 64), upsample_strides=(1, 2))),
    head=dict(share_channels=64, head_channels=32))
sim3d_common = dict(max_box_range=12.8)
train_dataloader = dict(batch_size=4, dataset=dict(
    _delete_=True, type='CachedDataset', drop_keys=('pts_semantic_mask', 'pts_instance_mask', 'scans'),
    dataset=dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=50, label_every=5,
                 num_scans=1, min_box_points=1, max_box_range=12.8, split='train', num_samples=300, seed=0)))
val_evaluator = dict(_delete_=True, type='JRDBMetric', kinds=('box', 'bev', 'centroid'), settings=('default',))
test_evaluator = val_evaluator
