# KITTI 3D object detection, 3 classes (Car / Pedestrian / Cyclist), LiDAR only.
# Layout: data/kitti/{ImageSets,training,testing}; prepare with
#   python tools/create_data.py kitti --root data/kitti
# which writes kitti_infos_{train,val,trainval,test}.json and the GT database used by ObjectSample.
dataset_type = 'KittiDataset'
data_root = 'data/kitti'
class_names = ['Car', 'Pedestrian', 'Cyclist']
point_cloud_range = [0, -39.68, -3, 69.12, 39.68, 1]
train_pipeline = [
    dict(type='ObjectSample', db_info_path=f'{data_root}/kitti_dbinfos_train.json', classes=class_names,
         sample_groups=dict(Car=15, Pedestrian=10, Cyclist=10), min_points=dict(Car=5, Pedestrian=5, Cyclist=5),
         max_difficulty=2, seed=0),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, seed=0),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.78539816, 0.78539816], scale_ratio_range=[0.95, 1.05], seed=0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='PointShuffle', seed=0),
]
test_pipeline = [dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range)]
train_dataloader = dict(batch_size=4, num_workers=4, shuffle=True,
                        dataset=dict(type=dataset_type, data_root=data_root, split='train', classes=class_names,
                                     ann_file=f'{data_root}/kitti_infos_train.json', pipeline=train_pipeline))
val_dataloader = dict(batch_size=1, num_workers=2, shuffle=False,
                      dataset=dict(type=dataset_type, data_root=data_root, split='val', classes=class_names,
                                   ann_file=f'{data_root}/kitti_infos_val.json', pipeline=test_pipeline,
                                   test_mode=True))
test_dataloader = val_dataloader
val_evaluator = dict(type='KittiMetric', classes=class_names, metrics=['bev', '3d'])
test_evaluator = val_evaluator
