# JRDB 2D-laser person detection (DR-SPAAM input: the merged 360 deg, 1091-beam scan, 10 scans, stride 1)
# on the thesis split. Centres are in the laser frame; DistanceAP gives AP at 0.3 / 0.5 m.
# For the thesis's 2D-vs-3D comparison evaluate with JRDBMetric (centroid AP) on base-frame centres instead.
dataset_type = 'JRDBDataset'
data_root = 'data/jrdb/'
common = dict(type=dataset_type, data_root=data_root, labels=True, load_laser=True, load_points=False, num_scans=10,
              scan_stride=1)
train_dataloader = dict(batch_size=8, num_workers=4, shuffle=True, dataset=dict(**common, split='thesis_train'))
val_dataloader = dict(batch_size=8, num_workers=2, shuffle=False,
                      dataset=dict(**common, split='thesis_test', test_mode=True))
test_dataloader = val_dataloader
val_evaluator = dict(type='DistanceAP', radii=[0.3, 0.5])
test_evaluator = val_evaluator
