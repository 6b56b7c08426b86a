# The 2D-vs-3D study on the synthetic paired world (Sim3DLidar, JRDB-like): DR-SPAAM on the 2D laser vs
# CenterPoint on the two 16-beam LiDARs, plus their late fusion, on the same test frames.
#   python tools/compare_2d_3d.py configs/study/compare_sim3d_jrdb.py \
#       --laser-checkpoint work_dirs/dr_spaam_small_sim3d_gt/latest.pth \
#       --lidar-checkpoint work_dirs/centerpoint_small_sim3d_jrdb/latest.pth
title = '2D vs 3D person detection on the synthetic paired world (Sim3DLidar, JRDB-like preset)'
laser_detector = dict(config='configs/study/dr_spaam_small_sim3d_gt.py')
lidar_detector = dict(config='configs/study/centerpoint_small_sim3d_jrdb.py')
sim = dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'], seq_len=40, label_every=2, num_scans=3,
           min_box_points=1, max_box_range=12.8)
dataset = dict(sim, split='test', num_samples=60, seed=0)
max_range = 12.8                 # GT boxes are labelled to 12.8 m here; farther detections are dropped
# thesis 6.2: DR-SPAAM's boxes get the mean height of the training boxes
box_height = dict(dataset=dict(sim, split='train', num_samples=20, seed=0), num_frames=20)
# short CPU schedules leave BN running stats stale (VoxelNet BN momentum 0.01): recompute them on training frames
precise_bn = dict(dataset=dict(sim, split='train', num_samples=20, seed=0), num_frames=20)
fusion = dict(match_radius=0.5, score_fusion='noisy_or', unmatched_weight=(0.7, 0.7), nms_radius=0.5)
study = dict(radii=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0], distance_bins=list(range(0, 12)),
             crowd_bins=[0, 1, 2, 3, 4, 5])
