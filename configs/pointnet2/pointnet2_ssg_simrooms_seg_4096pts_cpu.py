# PointNet++ (SSG) segmentation on SimRooms, cut further than pointnet2_ssg_simrooms_seg_cpu.py so that
# it can reach a plateau within about 45 minutes on one CPU thread: rooms of 4096 points (train, val and
# test) and half the set-abstraction centres (512/128/32/8) per level, the same half widths, batch 4,
# and 3000 iterations of cosine AdamW at lr 4e-3 (the 8192-point config was still rising at 1500).
_base_ = './pointnet2_ssg_simrooms_seg_cpu.py'

model = dict(backbone=dict(num_points=(512, 128, 32, 8)))
train_dataloader = dict(dataset=dict(num_points=4096))
val_dataloader = dict(dataset=dict(num_points=4096))
test_dataloader = dict(dataset=dict(num_points=4096))
optimizer = dict(lr=4e-3)
train_cfg = dict(max_iters=3000, val_interval=300)
default_hooks = dict(checkpoint=dict(interval=300))
