# DR-SPAAM (W = 11, alpha = 0.5) on the synthetic Sim2DLaser (DROW preset); short CPU schedule.
# Samples carry the last 10 scans; back-propagation through the 5 most recent (grad_frames) saves CPU.
_base_ = ['./_base_/dr_spaam_model.py', './_base_/sim2d_drow_data.py', './_base_/sim2d_schedule.py',
          '../_base_/default_runtime.py']
model = dict(grad_frames=5)
train_dataloader = dict(dataset=dict(num_scans=10))
val_dataloader = dict(dataset=dict(num_scans=10))
test_dataloader = dict(dataset=dict(num_scans=10))
