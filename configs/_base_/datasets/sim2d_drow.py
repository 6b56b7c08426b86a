# Sim2DLaser, DROW preset (SICK S300: 450 beams over 224.5 deg, 12.5 Hz): synthetic, generated on the fly.
# Labels on every 5th frame as in DROW; num_scans=1 is DROW (T=1), set 10 for DR-SPAAM.
dataset_type = 'Sim2DLaser'
sim2d_common = dict(type=dataset_type, preset='drow', seq_len=100, label_every=5, num_scans=1, scan_stride=1,
                    label_filter='visible', min_points=5, visible_radius=0.5)
train_dataloader = dict(batch_size=8, num_workers=0, shuffle=True,
                        dataset=dict(**sim2d_common, split='train', num_samples=4000, seed=0))
val_dataloader = dict(batch_size=8, num_workers=0, shuffle=False,
                      dataset=dict(**sim2d_common, split='val', num_samples=500, seed=0))
test_dataloader = dict(batch_size=8, num_workers=0, shuffle=False,
                       dataset=dict(**sim2d_common, split='test', num_samples=1000, seed=0))
