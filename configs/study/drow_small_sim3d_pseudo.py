# drow_small_sim3d_gt.py trained on pseudo-labels of the same 80 frames (plain BCE), thesis 5.4.
_base_ = './drow_small_sim3d_gt.py'
train_dataloader = dict(dataset=dict(_delete_=True, type='PseudoLabelDataset', source='detections', cache=True,
                                     dataset=dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=40,
                                                  label_every=2, num_scans=1, split='train', num_samples=80, seed=0)))
