# DR-SPAAM (thesis chapter 4): DROW's blocks 1-2, SPAAM over a window of W neighbours with update
# rate alpha (thesis: W=11, alpha=0.5 on DROW; W=17 on JRDB), DROW's blocks 3-4.
_base_ = './drow_model.py'
model = dict(
    _delete_=True,
    type='DRSPAAM',
    window=11,
    alpha=0.5,
    embed_channels=64,
    spatial_attention=True,
    auto_regressive=True,
    num_frames=10,           # the last 10 scans per sample, as in the thesis
    cutout=dict(width=1.0, depth=1.0, num_points=56, mode='area', max_range=29.96),
    stride=1,                # spatial subsampling: every n-th beam is a cutout centre (thesis table 6.3)
    channels=((64, 64, 128), (128, 128, 256), (256, 256, 512), (256, 128)),
    fuse_after=2,            # temporal fusion after block 2
    box_head=False,          # True: also regress BEV boxes (thesis eq. 6.1) from 'gt_boxes_bev'
    dropout=0.5,
    pos_radius=0.4,
    reg_loss='l1',
    postprocess=dict(type='nms', radius=0.5, score_thresh=0.05),
)
