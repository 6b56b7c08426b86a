# nuScenes LiDAR detection, 10 classes, keyframe + 9 previous sweeps with a time-lag channel
# (points: x, y, z, intensity, time lag). Layout: data/nuscenes/{v1.0-trainval,samples,sweeps,maps}; prepare with
#   python tools/create_data.py nuscenes --root data/nuscenes --version v1.0-trainval
# (nuscenes_infos_{train,val}.json: poses, sweep transforms and boxes, so training never loads the tables).
dataset_type = 'NuScenesDataset'
data_root = 'data/nuscenes'
version = 'v1.0-trainval'
class_names = ['car', 'truck', 'construction_vehicle', 'bus', 'trailer', 'barrier', 'motorcycle', 'bicycle',
               'pedestrian', 'traffic_cone']
point_cloud_range = [-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]
train_pipeline = [
    dict(type='ObjectSample', db_info_path=f'{data_root}/nuscenes_dbinfos_train.json', classes=class_names,
         num_point_features=5, seed=0,
         sample_groups=dict(car=2, truck=3, construction_vehicle=7, bus=4, trailer=6, barrier=2, motorcycle=6,
                            bicycle=6, pedestrian=2, traffic_cone=2),
         min_points={c: 5 for c in class_names}, max_difficulty=-1),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.3925, 0.3925], scale_ratio_range=[0.95, 1.05],
         translation_std=[0, 0, 0], seed=0),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, flip_ratio_bev_vertical=0.5, seed=0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='PointShuffle', seed=0),
]
test_pipeline = [dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range)]
common = dict(type=dataset_type, data_root=data_root, version=version, classes=class_names, load_sweeps=9)
train_dataloader = dict(batch_size=4, num_workers=4, shuffle=True,
                        dataset=dict(**common, ann_file=f'{data_root}/nuscenes_infos_train.json', pipeline=train_pipeline))
val_dataloader = dict(batch_size=1, num_workers=2, shuffle=False,
                      dataset=dict(**common, ann_file=f'{data_root}/nuscenes_infos_val.json', pipeline=test_pipeline,
                                   test_mode=True))
test_dataloader = val_dataloader
val_evaluator = dict(type='NuScenesMetric', data_root=data_root, version=version, eval_set='val', classes=class_names)
test_evaluator = val_evaluator
