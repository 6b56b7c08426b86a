# JRDB 3D person detection on the thesis split (17 train / 10 test sequences of the JRDB train set, table 5.1).
# Layout: data/jrdb/train_dataset/{pointclouds,labels,lasers,timestamps,calibration,...};
# prepare the laser/camera association with: python tools/create_data.py jrdb --root data/jrdb
# Evaluation: AP_box / AP_BEV / AP_centroid under the default (>= 10 3D points) and 2D-visible
# (>= 5 laser points within 0.5 m) settings, with distance and crowd bins.
dataset_type = 'JRDBDataset'
data_root = 'data/jrdb/'
point_cloud_range = [-20.0, -20.0, -2.0, 20.0, 20.0, 4.0]
train_pipeline = [
    dict(type='GlobalRotScaleTrans', rot_range=[-3.14159265, 3.14159265], scale_ratio_range=[0.95, 1.05], seed=0),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, seed=0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='PointShuffle', seed=0),
]
test_pipeline = [dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range)]
train_dataloader = dict(batch_size=4, num_workers=4, shuffle=True,
                        dataset=dict(type=dataset_type, data_root=data_root, split='thesis_train', labels=True,
                                     load_laser='auto', pipeline=train_pipeline))
val_dataloader = dict(batch_size=1, num_workers=2, shuffle=False,
                      dataset=dict(type=dataset_type, data_root=data_root, split='thesis_test', labels=True,
                                   load_laser=True, pipeline=test_pipeline, test_mode=True))
test_dataloader = val_dataloader
val_evaluator = dict(type='JRDBMetric', settings=['default', '2d_visible'], distance_bins=list(range(0, 20)),
                     crowd_bins=[0, 1, 2, 3, 4, 5])
test_evaluator = val_evaluator
