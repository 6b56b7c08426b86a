# Real-time DR-SPAAM preset on the DROW dataset, thesis training setup (10 scans, batch 8, Adam 1e-3 -> 1e-6, 40 epochs).
_base_ = ['../_base_/default_runtime.py', './_base_/dr_spaam_rt_model.py', './_base_/drow_data.py', './_base_/thesis_schedule.py']
train_dataloader = dict(dataset=dict(num_scans=10))
val_dataloader = dict(dataset=dict(num_scans=10))
test_dataloader = dict(dataset=dict(num_scans=10))
