# The small DROW of drow_small_sim3d_gt.py pretrained on another synthetic world (Sim2DLaser, JRDB preset:
# a 2D-only world with other people, walls and noise): the "pretrained elsewhere" starting point of the
# online fine-tuning run (thesis 5.5.4 fine-tunes a DROW pretrained on the DROW dataset on JRDB).
_base_ = './drow_small_sim3d_gt.py'
train_dataloader = dict(dataset=dict(_delete_=True, type='CachedDataset',
                                     dataset=dict(type='Sim2DLaser', preset='jrdb', seq_len=100, label_every=1,
                                                  num_scans=1, label_filter='visible', min_points=5,
                                                  visible_radius=0.5, split='train', num_samples=200, seed=0)))
