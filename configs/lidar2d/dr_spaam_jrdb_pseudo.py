# DR-SPAAM (W = 17) on JRDB pseudo-labels (thesis 5.5.3): the shipped stitched-image Faster R-CNN
# detections label the merged 2D laser of the thesis train split; evaluated on the test split against
# the 3D annotations. 20 epochs, batch 4, Adam 1e-3 decayed to 1e-6; scans cropped for training.
_base_ = ['./dr_spaam_jrdb.py']
model = dict(train_crop=1000, crop_person_prob=0.5, cls_loss=None)
train_dataloader = dict(
    batch_size=4,
    dataset=dict(_delete_=True, type='PseudoLabelDataset', source='detections', jrdb_laser_z=-0.5,
                 pseudo_label=dict(score_thresh=0.75, max_aspect_ratio=0.45, max_overlap=0.4),
                 pos_radius=0.4, reg_radius=0.8, min_points=5,
                 dataset=dict(type='JRDBDataset', data_root='data/jrdb', split='thesis_train', load_laser=True,
                              labels='auto', load_points=False, num_scans=10)))
train_cfg = dict(by_epoch=True, max_epochs=20, val_interval=5)
