# DROW, T = 5, on JRDB with the thesis training setup (batch 8, Adam 1e-3 -> 1e-6, 40 epochs).
_base_ = ['../_base_/default_runtime.py', './_base_/drow_model.py', './_base_/jrdb_data.py', './_base_/thesis_schedule.py']
model = dict(num_frames=5)
train_dataloader = dict(dataset=dict(num_scans=5))
val_dataloader = dict(dataset=dict(num_scans=5))
test_dataloader = dict(dataset=dict(num_scans=5))
