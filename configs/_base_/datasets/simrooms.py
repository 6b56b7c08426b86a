# SimRooms: furnished indoor rooms as coloured surface points (ScanNet-like, 20 benchmark classes for
# segmentation, 18 object classes with axis-aligned boxes for detection). Generated on the fly.
dataset_type = 'SimRooms'
simrooms_common = dict(type=dataset_type, num_points=40000, color_scale=1.0)
train_dataloader = dict(batch_size=4, num_workers=0, shuffle=True,
                        dataset=dict(**simrooms_common, split='train', num_samples=400, seed=0))
val_dataloader = dict(batch_size=4, num_workers=0, shuffle=False,
                      dataset=dict(**simrooms_common, split='val', num_samples=50, seed=0))
test_dataloader = dict(batch_size=4, num_workers=0, shuffle=False,
                       dataset=dict(**simrooms_common, split='test', num_samples=100, seed=0))
