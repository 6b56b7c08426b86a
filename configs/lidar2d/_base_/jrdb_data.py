# JRDB's merged 360 deg 2D laser (1091 beams), thesis split (table 5.1); num_scans set per model.
dataset_type = 'JRDBDataset'
data_root = 'data/jrdb'
jrdb_common = dict(type=dataset_type, data_root=data_root, load_laser=True, labels=True, num_scans=1)
train_dataloader = dict(batch_size=8, num_workers=2, shuffle=True, dataset=dict(**jrdb_common, split='thesis_train'))
val_dataloader = dict(batch_size=8, num_workers=2, shuffle=False, dataset=dict(**jrdb_common, split='thesis_test'))
test_dataloader = dict(batch_size=8, num_workers=2, shuffle=False, dataset=dict(**jrdb_common, split='thesis_test'))
