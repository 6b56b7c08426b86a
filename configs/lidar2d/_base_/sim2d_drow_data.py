# Sim2DLaser, DROW preset (450 beams over 224.5 deg), sized for a CPU: 800 training samples (40
# sequences, all held in the generator's cache after the first pass), 100 val and 200 test samples.
_base_ = '../../_base_/datasets/sim2d_drow.py'
train_dataloader = dict(dataset=dict(num_samples=800))
val_dataloader = dict(dataset=dict(num_samples=100))
test_dataloader = dict(dataset=dict(num_samples=200))
