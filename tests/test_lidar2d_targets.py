"""Per-point targets, offset encoding, loss/predict contract incl. the optional BEV box head."""
import math

import numpy as np
import pytest
import torch

from lidar3d.models.lidar2d import DROW
from lidar3d.models.lidar2d.targets import assign_targets, decode_offsets, encode_offsets

TINY = dict(channels=((8, 8), (8, 16), (16,)), fuse_after=2, cutout=dict(num_points=16), dropout=0.0)
ANGLES = torch.linspace(-math.radians(112.25), math.radians(112.25), 450)


def test_offsets_roundtrip_and_rotation_invariance():
    pts = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    ang = torch.tensor([0.0, math.pi / 2])
    centres = pts + torch.tensor([[0.2, 0.1], [-0.1, 0.2]])
    off = encode_offsets(centres, pts, ang)
    torch.testing.assert_close(decode_offsets(off, pts, ang), centres)
    torch.testing.assert_close(off[0], torch.tensor([0.2, 0.1]))
    torch.testing.assert_close(off[1], torch.tensor([0.2, 0.1]))     # same geometry, rotated by 90 deg


def test_assign_targets_positive_ignore_negative_and_no_return():
    ranges = torch.tensor([[2.0, 2.0, 2.0, 29.96]])
    angles = torch.tensor([0.0, 0.15, 0.5, 0.0])
    gt = [np.array([[2.1, 0.0]])]
    t = assign_targets(ranges, angles, gt, max_range=29.96, pos_radius=0.4, neg_radius=0.8)
    # beam 0: 0.1 m away -> positive; beam 1: ~0.32 m -> positive; beam 2: ~0.98 m -> negative; no return -> negative
    assert t["cls"].tolist() == [[1.0, 1.0, 0.0, 0.0]]
    assert t["gt_index"].tolist() == [[0, 0, -1, -1]]
    torch.testing.assert_close(t["offsets"][0, 0], torch.tensor([0.1, 0.0]))
    t2 = assign_targets(torch.tensor([[2.0, 2.5]]), torch.tensor([0.0, 0.0]), [np.array([[2.0, 0.6]])],
                        max_range=29.96, pos_radius=0.4, neg_radius=0.8)
    assert t2["cls"].tolist() == [[-1.0, -1.0]]                     # between the radii: ignored
    empty = assign_targets(ranges, angles, [np.zeros((0, 2))], max_range=29.96)
    assert empty["cls"].tolist() == [[0.0, 0.0, 0.0, 0.0]]


def test_box_head_loss_and_predicted_boxes():
    torch.manual_seed(0)
    model = DROW(box_head=True, **TINY)
    scans = torch.full((2, 1, 450), 6.0)
    scans[:, :, 220:226] = 2.0
    batch = dict(scans=scans, scan_angles=ANGLES.expand(2, -1), gt_centers=[np.array([[2.05, 0.0]])] * 2,
                 gt_boxes_bev=[np.array([[2.05, 0.0, 0.5, 0.8, 0.3]])] * 2)
    losses = model.loss(batch)
    assert set(losses) >= {"loss_cls", "loss_reg", "loss_box"} and torch.isfinite(losses["loss_box"])
    sum(v for k, v in losses.items() if k.startswith("loss")).backward()
    assert model.net.box_head.weight.grad.abs().sum() > 0
    model.eval()
    pred = model.predict(batch)
    assert len(pred) == 2 and pred[0]["boxes"].shape == (len(pred[0]["scores"]), 5)
    np.testing.assert_allclose(pred[0]["boxes"][:, :2], pred[0]["centers"])
    with pytest.raises(KeyError, match="gt_centers"):
        model.train().loss(dict(scans=scans, scan_angles=ANGLES))
