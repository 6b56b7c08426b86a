"""CenterPoint end to end: overfits two synthetic scenes, attention types swap via cfg-options, bad input."""
import math

import pytest
import torch
from torch.nn.modules.batchnorm import _BatchNorm

from lidar3d.config import Config
from lidar3d.datasets.collate import collate
from lidar3d.evaluation.box_ap import BoxAP
from lidar3d.registry import MODELS, build

CLASSES = ["car", "pedestrian"]
PC_RANGE = [-12.8, -12.8, -2.0, 12.8, 12.8, 2.0]


def box_side_points(box, n, g):
    """``n`` points on the four vertical faces of a rotated box (what a LiDAR sees of it)."""
    u = torch.rand(n, 3, generator=g) - 0.5
    face = torch.randint(0, 2, (n,), generator=g)
    u[torch.arange(n), face] = torch.randint(0, 2, (n,), generator=g) * 1.0 - 0.5
    local = u * box[3:6]
    c, s = math.cos(float(box[6])), math.sin(float(box[6]))
    xy = torch.stack([local[:, 0] * c - local[:, 1] * s, local[:, 0] * s + local[:, 1] * c], 1) + box[:2]
    return torch.cat([xy, local[:, 2:3] + box[2]], 1)


def make_scene(seed, num_objects=6):
    """Cars (4 x 1.8 x 1.5 m) and pedestrians (0.6 x 0.6 x 1.7 m) on a ground plane at z = -1."""
    g = torch.Generator().manual_seed(seed)
    boxes, labels, pts = [], [], []
    for i in range(num_objects):
        lab = i % 2
        size = torch.tensor([4.0, 1.8, 1.5]) if lab == 0 else torch.tensor([0.6, 0.6, 1.7])
        xy = (torch.rand(2, generator=g) - 0.5) * 20
        yaw = (torch.rand(1, generator=g) - 0.5) * 2 * math.pi
        box = torch.cat([xy, size[2:3] / 2 - 1.0, size, yaw])
        boxes.append(box)
        labels.append(lab)
        pts.append(box_side_points(box, 300 if lab == 0 else 80, g))
    pts.append(torch.cat([(torch.rand(2000, 2, generator=g) - 0.5) * 25.6, torch.full((2000, 1), -1.0)], 1))
    xyz = torch.cat(pts)
    return dict(points=torch.cat([xyz, torch.rand(xyz.shape[0], 1, generator=g)], 1),
                gt_boxes=torch.stack(boxes), gt_labels=torch.tensor(labels))


def tiny_cfg(attention=None):
    return dict(type="CenterPoint", class_names=CLASSES,
                backbone=dict(type="VoxelNet", in_channels=4, voxel_size=[0.2, 0.2, 0.5], point_cloud_range=PC_RANGE,
                              middle_encoder=dict(type="SparseEncoder", base_channels=8, output_channels=32,
                                                  encoder_channels=((8,), (16, 16)), encoder_paddings=((1,), (1, 1)),
                                                  attention=attention),
                              backbone=dict(type="SECOND", out_channels=(32, 64), layer_nums=(1, 1), layer_strides=(1, 2)),
                              neck=dict(type="SECONDFPN", out_channels=(32, 32), upsample_strides=(1, 2))),
                head=dict(type="CenterHead", tasks=[["car"], ["pedestrian"]], share_channels=32, head_channels=32,
                          test_cfg=dict(score_threshold=0.1, nms_type="circle", nms_radius=[2.0, 0.5])))


def recalibrate_batchnorm(model, batch, passes=2):
    """Replace BN running statistics (backbone and head) by the exact average over ``batch`` (precise BN):
    the backbone's BN momentum of 0.01 is tuned for long schedules, not for a 60-step overfit."""
    for m in model.modules():
        if isinstance(m, _BatchNorm):
            m.reset_running_stats()
            m.momentum = None
    model.train()
    with torch.no_grad():
        for _ in range(passes):
            model.head(model.extract_bev(batch))
    model.eval()


def overfit(steps):
    torch.manual_seed(0)
    model = build(tiny_cfg(), MODELS)
    batch = collate([make_scene(0), make_scene(1)])
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    for _ in range(steps):
        losses = model.loss(batch)
        opt.zero_grad()
        sum(v for k, v in losses.items() if k.startswith("loss")).backward()
        opt.step()
    recalibrate_batchnorm(model, batch)
    metric = BoxAP(CLASSES, (0.5, 0.7), "bev")
    metric.process(model.predict(batch), batch)
    return metric.evaluate()


def test_overfits_two_scenes():
    out = overfit(60)
    assert out["mAP_bev@0.5"] >= 0.9, out


@pytest.mark.slow
def test_overfits_two_scenes_long():
    out = overfit(300)
    assert out["mAP_bev@0.5"] >= 0.99 and out["mAP_bev@0.7"] >= 0.9, out


@pytest.mark.parametrize("attention", ["Full", "Local", "BigBird", "GHA"])
def test_attention_types_swap_via_cfg_options(attention):
    block = dict(type="AttentionBlock", attention=dict(type="GHA"), channels=16, ffn_channels=32, num_layers=1,
                 num_heads=2)
    cfg = Config(dict(model=tiny_cfg(block)))
    cfg.merge_from_dotlist([f"model.backbone.middle_encoder.attention.attention.type={attention}"])
    model = build(cfg.to_dict()["model"], MODELS)
    assert type(model.backbone.middle_encoder.attention.attention).__name__.lower().startswith(
        {"Full": "full", "Local": "local", "BigBird": "bigbird", "GHA": "global"}[attention])
    losses = model.loss(collate([make_scene(2, num_objects=2)]))
    assert torch.isfinite(losses["loss_heatmap"]) and torch.isfinite(losses["loss_bbox"])


def test_bad_input_errors():
    model = build(tiny_cfg(), MODELS)
    batch = collate([make_scene(3, num_objects=2)])
    with pytest.raises(ValueError, match="in_channels"):
        model.loss(dict(batch, points=batch["points"][:, :4]))
    pts = batch["points"].clone()
    pts[7, 1] = float("inf")
    with pytest.raises(ValueError, match="row 7"):
        model.loss(dict(batch, points=pts))
    with pytest.raises(KeyError, match="points"):
        model.loss({"gt_boxes": batch["gt_boxes"]})
