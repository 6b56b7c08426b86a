# Real-time DR-SPAAM preset (see _base_/dr_spaam_rt_model.py) on Sim2DLaser (DROW preset), short CPU schedule.
# This is the config `make demo` trains.
_base_ = ['../_base_/default_runtime.py', './_base_/dr_spaam_rt_model.py', './_base_/sim2d_drow_data.py', './_base_/sim2d_schedule.py']
model = dict(num_frames=5, grad_frames=3)
train_dataloader = dict(dataset=dict(num_scans=5))
val_dataloader = dict(dataset=dict(num_scans=5))
test_dataloader = dict(dataset=dict(num_scans=5))
