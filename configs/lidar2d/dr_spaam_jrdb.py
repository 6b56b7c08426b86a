# DR-SPAAM (W = 17, alpha = 0.5) on JRDB, thesis training setup: the last 10 scans per sample,
# batch 8, Adam 1e-3 decayed exponentially to 1e-6 over 40 epochs.
_base_ = ['../_base_/default_runtime.py', './_base_/dr_spaam_model.py', './_base_/jrdb_data.py', './_base_/thesis_schedule.py']
model = dict(window=17)
train_dataloader = dict(dataset=dict(num_scans=10))
val_dataloader = dict(dataset=dict(num_scans=10))
test_dataloader = dict(dataset=dict(num_scans=10))
