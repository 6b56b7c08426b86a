# ScanNet v2 scenes, shared by the segmentation and the detection bases: the loaders of the train and
# val splits. A child sets `train_pipeline` (the train loader picks it up) and its evaluator.
dataset_type = 'ScanNetDataset'
data_root = 'data/scannet/'
train_pipeline = []
train_dataloader = dict(batch_size=8, num_workers=4, shuffle=True,
                        dataset=dict(type=dataset_type, data_root=data_root, split='train', pipeline=train_pipeline))
val_dataloader = dict(batch_size=1, num_workers=2, shuffle=False,
                      dataset=dict(type=dataset_type, data_root=data_root, split='val', test_mode=True))
test_dataloader = val_dataloader
