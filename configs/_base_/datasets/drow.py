# DROW v2 (SICK S300: 450 beams, 225 deg, 0.5 deg; annotations on every 5th scan of some batches).
# Layout: data/DROWv2-data/{train,val,test}/*.bag.{csv,wp,wc,wa,odom2} (the official split by recording);
# optional scan cache: python tools/create_data.py drow --root data/DROWv2-data
# num_scans=1 is DROW; set num_scans=10 for DR-SPAAM (thesis chapter 4).
dataset_type = 'DROWDataset'
data_root = 'data/DROWv2-data/'
common = dict(type=dataset_type, data_root=data_root, num_scans=1, scan_stride=1, classes=['person'])
train_dataloader = dict(batch_size=8, num_workers=4, shuffle=True, dataset=dict(**common, split='train'))
val_dataloader = dict(batch_size=8, num_workers=2, shuffle=False, dataset=dict(**common, split='val', test_mode=True))
test_dataloader = dict(batch_size=8, num_workers=2, shuffle=False, dataset=dict(**common, split='test', test_mode=True))
val_evaluator = dict(type='DistanceAP', radii=[0.3, 0.5])
test_evaluator = val_evaluator
