# DROW person detector with the thesis's cutouts (1.0 m x 1.0 m, 56 points, area resampling) and
# conv blocks 1->64->64->128, 128->128->256, 256->256->512, 512->256->128 (see lidar3d/models/lidar2d).
# DROW's original cutout is width=1.66, depth=2.0, num_points=48.
model = dict(
    type='DROW',
    num_frames=1,
    cutout=dict(width=1.0, depth=1.0, num_points=56, mode='area', max_range=29.96),
    stride=1,                # spatial subsampling: every n-th beam is a cutout centre (thesis table 6.3)
    channels=((64, 64, 128), (128, 128, 256), (256, 256, 512), (256, 128)),
    fuse_after=2,            # temporal fusion after block 2
    box_head=False,          # True: also regress BEV boxes (thesis eq. 6.1) from 'gt_boxes_bev'
    dropout=0.5,
    pos_radius=0.4,          # a point within 0.4 m of a person centre is a person point
    reg_loss='l1',           # thesis: L1 on the offsets, BCE on the classification
    postprocess=dict(type='nms', radius=0.5, score_thresh=0.05),
)
val_evaluator = dict(type='DistanceAP', radii=(0.3, 0.5))
test_evaluator = dict(type='DistanceAP', radii=(0.3, 0.5))
