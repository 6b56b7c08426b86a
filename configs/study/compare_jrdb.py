# The 2D-vs-3D study on JRDB (thesis chapter 6): DR-SPAAM (configs/lidar2d/dr_spaam_jrdb.py) vs CenterPoint
# (configs/centerpoint/centerpoint_voxelnet_jrdb.py) on the thesis test split, plus their late fusion.
#   python tools/compare_2d_3d.py configs/study/compare_jrdb.py --laser-checkpoint DR.pth --lidar-checkpoint CP.pth
title = '2D vs 3D person detection on JRDB'
laser_detector = dict(config='configs/lidar2d/dr_spaam_jrdb.py')
lidar_detector = dict(config='configs/centerpoint/centerpoint_voxelnet_jrdb.py')
jrdb = dict(type='JRDBDataset', data_root='data/jrdb', load_laser=True, labels=True, num_scans=10)
dataset = dict(jrdb, split='thesis_test')
box_height = dict(dataset=dict(jrdb, split='thesis_train', load_laser=False, load_points=False), num_frames=2000)
fusion = dict(match_radius=0.5, score_fusion='noisy_or', unmatched_weight=(0.7, 0.7), nms_radius=0.5)
study = dict(radii=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0], distance_bins=list(range(0, 19)),
             crowd_bins=[0, 1, 2, 3, 4, 5])
