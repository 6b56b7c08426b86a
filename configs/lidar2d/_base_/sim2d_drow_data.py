# Sim2DLaser, DROW preset (450 beams over 224.5 deg), smaller val/test splits so evaluation fits a CPU.
_base_ = '../../_base_/datasets/sim2d_drow.py'
val_dataloader = dict(dataset=dict(num_samples=200))
test_dataloader = dict(dataset=dict(num_samples=400))
