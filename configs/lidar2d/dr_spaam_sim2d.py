# DR-SPAAM (W = 11, alpha = 0.5) on the synthetic Sim2DLaser (DROW preset); short CPU schedule.
# To fit a CPU, samples carry the last 5 scans (the thesis uses 10, as the DROW/JRDB configs do; with
# alpha = 0.5 a scan 5 steps back weighs 3%) and back-propagation runs through the 3 most recent.
_base_ = ['../_base_/default_runtime.py', './_base_/dr_spaam_model.py', './_base_/sim2d_drow_data.py', './_base_/sim2d_schedule.py']
model = dict(num_frames=5, grad_frames=3)
train_dataloader = dict(dataset=dict(num_scans=5))
val_dataloader = dict(dataset=dict(num_scans=5))
test_dataloader = dict(dataset=dict(num_scans=5))
