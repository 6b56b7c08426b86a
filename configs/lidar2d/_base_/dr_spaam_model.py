# DR-SPAAM (thesis chapter 4): DROW's blocks 1-2, SPAAM over a window of W neighbours with update
# rate alpha (thesis: W=11, alpha=0.5 on DROW; W=17 on JRDB), DROW's blocks 3-4.
_base_ = './drow_model.py'
model = dict(   # merged into DROW's model: the same cutouts, blocks, dropout, targets and NMS
    type='DRSPAAM',
    window=11,
    alpha=0.5,
    embed_channels=64,
    spatial_attention=True,
    auto_regressive=True,
    num_frames=10,           # the last 10 scans per sample, as in the thesis
)
