# DROW, T = 1, on JRDB with the thesis training setup (batch 8, Adam 1e-3 -> 1e-6, 40 epochs).
_base_ = ['../_base_/default_runtime.py', './_base_/drow_model.py', './_base_/jrdb_data.py', './_base_/thesis_schedule.py']
model = dict(num_frames=1)
train_dataloader = dict(dataset=dict(num_scans=1))
val_dataloader = dict(dataset=dict(num_scans=1))
test_dataloader = dict(dataset=dict(num_scans=1))
