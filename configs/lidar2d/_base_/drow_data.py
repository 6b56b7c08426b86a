# The DROW dataset (SICK S300, 450 beams over 225 deg; persons only), official split by recording.
# Put DROWv2-data under data/DROWv2-data/{train,val,test}; num_scans is set by each model config.
dataset_type = 'DROWDataset'
data_root = 'data/DROWv2-data'
train_dataloader = dict(batch_size=8, num_workers=2, shuffle=True,
                        dataset=dict(type=dataset_type, data_root=data_root, split='train', num_scans=1))
val_dataloader = dict(batch_size=8, num_workers=2, shuffle=False,
                      dataset=dict(type=dataset_type, data_root=data_root, split='val', num_scans=1))
test_dataloader = dict(batch_size=8, num_workers=2, shuffle=False,
                       dataset=dict(type=dataset_type, data_root=data_root, split='test', num_scans=1))
