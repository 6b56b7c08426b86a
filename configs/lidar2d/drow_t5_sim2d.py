# DROW, T = 5, on the synthetic Sim2DLaser (DROW preset); short CPU schedule (see _base_/sim2d_schedule.py).
_base_ = ['../_base_/default_runtime.py', './_base_/drow_model.py', './_base_/sim2d_drow_data.py', './_base_/sim2d_schedule.py']
model = dict(num_frames=5)
train_dataloader = dict(dataset=dict(num_scans=5))
val_dataloader = dict(dataset=dict(num_scans=5))
test_dataloader = dict(dataset=dict(num_scans=5))
