"""CenterHead: Gaussian targets, radius, decode of perfect maps, loss decreases on a fixed BEV map."""
import math

import pytest
import torch

from lidar3d.models.heads.center_head import CenterHead
from lidar3d.models.heads.center_head_targets import (build_center_targets, draw_gaussian_heatmaps,
                                                      gaussian_radius, split_groups)
from lidar3d.ops.boxes import box_iou_bev

PC_RANGE = [-8.0, -6.4, -2.0, 8.0, 6.4, 2.0]


def make_head(**kw):
    args = dict(in_channels=16, class_names=["car", "person"], point_cloud_range=PC_RANGE,
                tasks=[["car"], ["person"]], share_channels=16, head_channels=16,
                test_cfg=dict(score_threshold=0.3, nms_type="circle", nms_radius=0.5))
    args.update(kw)
    return CenterHead(**args)


def scene_boxes():
    boxes = torch.tensor([[2.3, 1.1, -0.5, 4.0, 1.8, 1.5, 0.4],
                          [-4.1, -2.7, -0.3, 3.5, 1.6, 1.4, -2.0],
                          [0.7, 3.3, 0.0, 0.6, 0.6, 1.7, 1.0]])
    return boxes, torch.tensor([0, 0, 1])


def test_gaussian_peak_at_centre_cell():
    boxes, labels = scene_boxes()
    cell = (0.2, 0.2)
    t = build_center_targets([boxes], [labels], [0], (64, 80), PC_RANGE[:2], cell, 0)
    assert t.heatmap.shape == (1, 1, 64, 80)
    assert t.batch.tolist() == [0, 0]  # the two cars of group [0]
    for k, b in enumerate(boxes[:2]):
        ix = int((b[0] - PC_RANGE[0]) // cell[0])
        iy = int((b[1] - PC_RANGE[1]) // cell[1])
        assert (t.ix[k], t.iy[k]) == (ix, iy)
        assert t.heatmap[0, 0, iy, ix] == 1.0
        patch = t.heatmap[0, 0, iy - 3:iy + 4, ix - 3:ix + 4]
        assert patch.argmax() == 24 and (patch < 1).sum() == 48  # unique peak, decaying around it
    assert (t.heatmap == 1).sum() == 2
    # the regression target holds the sub-cell offset, z, log size and sin/cos yaw
    assert torch.allclose(t.targets[0, 2:], torch.cat([boxes[0, 2:3], boxes[0, 3:6].log(),
                                                       boxes[0, 6:7].sin(), boxes[0, 6:7].cos()]), atol=1e-6)


def test_out_of_map_and_empty_boxes():
    boxes = torch.tensor([[100.0, 0, 0, 1, 1, 1, 0]])
    t = build_center_targets([boxes, torch.zeros(0, 7)], [torch.tensor([0]), torch.zeros(0, dtype=torch.long)],
                             [0], (32, 40), PC_RANGE[:2], (0.4, 0.4), 0)
    assert t.heatmap.sum() == 0 and t.batch.numel() == 0 and t.heatmap.shape[0] == 2


def test_gaussian_radius_values():
    # hand-computed for a 10 x 10 cell box at overlap 0.7: the "both corners outside" root wins,
    # r = (-2 o s + sqrt(4 o^2 s^2 + 16 o (1 - o) h w)) / 2 with s = h + w = 20 -> 2.7332
    r = gaussian_radius(torch.tensor([10.0]), torch.tensor([10.0]), 0.7)
    assert torch.isclose(r, torch.tensor([2.7332]), atol=1e-3)
    # larger boxes get larger radii; a stricter overlap gives smaller radii
    sizes = torch.tensor([2.0, 5.0, 10.0, 20.0])
    r = gaussian_radius(sizes, sizes, 0.1)
    assert (r.diff() > 0).all()
    assert (gaussian_radius(sizes, sizes, 0.7) < r).all()


def test_draw_overlap_takes_max():
    heat = draw_gaussian_heatmaps(torch.tensor([[5, 5], [6, 5]]), torch.tensor([2, 2]), torch.tensor([0, 0]),
                                  torch.tensor([0, 0]), (1, 1, 12, 12))
    assert heat[0, 0, 5, 5] == 1 and heat[0, 0, 5, 6] == 1


def test_unknown_task_class_raises():
    with pytest.raises(KeyError, match="bus"):
        split_groups(["car"], [["bus"]])
    with pytest.raises(KeyError, match="bogus"):
        make_head(test_cfg=dict(bogus=1))


def test_perfect_maps_decode_to_gt():
    """Logits built from the targets decode (top-K, local max, NMS) back to the ground-truth boxes."""
    head = make_head().eval()
    boxes, labels = scene_boxes()
    feats = torch.zeros(1, 16, 32, 40)  # cells of 0.4 x 0.4 m
    cell = head.cell_size(feats)
    outs = []
    for group in head.groups:
        t = build_center_targets([boxes], [labels], group, (32, 40), PC_RANGE[:2], cell, 0)
        heat = torch.where(t.heatmap >= 1, torch.tensor(5.0), torch.tensor(-5.0))
        reg = torch.zeros(1, 8, 32, 40)
        reg[t.batch, :, t.iy, t.ix] = t.targets
        outs.append(dict(heatmap=heat, reg=reg[:, 0:2], height=reg[:, 2:3], dim=reg[:, 3:6], rot=reg[:, 6:8]))
    head.forward = lambda f: outs
    pred = head.predict(feats)[0]
    assert pred["boxes_3d"].shape == (3, 7)
    order = pred["boxes_3d"][:, 0].argsort()
    gt_order = boxes[:, 0].argsort()
    assert torch.allclose(pred["boxes_3d"][order], boxes[gt_order], atol=1e-5)
    assert pred["labels_3d"][order].tolist() == labels[gt_order].tolist()


def test_head_loss_decreases_and_predicts():
    torch.manual_seed(0)
    head = make_head(with_velocity=True, class_names=["car", "person"])
    boxes, labels = scene_boxes()
    boxes = torch.cat([boxes, torch.randn(3, 2)], 1)
    feats = torch.randn(2, 16, 32, 40)
    opt = torch.optim.Adam(head.parameters(), lr=1e-2)
    first = None
    for _ in range(40):
        losses = head.loss(feats, [boxes, boxes[:1]], [labels, labels[:1]])
        total = losses["loss_heatmap"] + losses["loss_bbox"]
        first = float(total.detach()) if first is None else first
        opt.zero_grad()
        total.backward()
        opt.step()
    assert float(total.detach()) < 0.5 * first
    assert float(losses["num_pos"]) == 4
    head.eval()
    preds = head.predict(feats)
    assert len(preds) == 2 and preds[0]["boxes_3d"].shape[1] == 9
    assert preds[0]["scores_3d"].shape[0] == preds[0]["labels_3d"].shape[0]
    if preds[0]["boxes_3d"].shape[0]:
        assert (preds[0]["scores_3d"] >= 0.3).all()
