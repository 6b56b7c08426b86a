"""3DETR: Hungarian matching on hand-made costs, shapes, bad input, overfitting a few synthetic rooms."""
import numpy as np
import pytest
import torch

from lidar3d.datasets.collate import collate
from lidar3d.evaluation.box_ap import BoxAP
from lidar3d.models.heads.three_detr_matcher import HungarianMatcher, hungarian_assign
from lidar3d.registry import HEADS, MODELS, build

CLASSES = ["cube", "bench"]


def box_surface(box, n, g):
    """``n`` points on the faces of an axis-aligned box ``(x, y, z, dx, dy, dz, yaw=0)``."""
    u = torch.rand(n, 3, generator=g) - 0.5
    face = torch.randint(0, 3, (n,), generator=g)
    u[torch.arange(n), face] = torch.randint(0, 2, (n,), generator=g) * 1.0 - 0.5
    return box[:3] + u * box[3:6]


def make_room(seed, num_objects=4, points_per_object=150):
    """A floor with cubes (0.8 m) and benches (1.6 x 0.6 x 0.4 m) standing on it, points with a colour."""
    g = torch.Generator().manual_seed(seed)
    boxes, labels, pts = [], [], []
    for i in range(num_objects):
        lab = i % 2
        size = torch.tensor([0.8, 0.8, 0.8]) if lab == 0 else torch.tensor([1.6, 0.6, 0.4])
        size = size * (0.9 + 0.2 * torch.rand(3, generator=g))
        xy = torch.tensor([-1.5 + 1.0 * i, (i % 2) - 0.5]) + 0.1 * torch.randn(2, generator=g)
        box = torch.cat([xy, size[2:3] / 2, size, torch.zeros(1)])
        boxes.append(box)
        labels.append(lab)
        pts.append(box_surface(box, points_per_object, g))
    pts.append(torch.cat([(torch.rand(200, 2, generator=g) - 0.5) * torch.tensor([5.0, 3.0]), torch.zeros(200, 1)], 1))
    xyz = torch.cat(pts)
    return dict(points=torch.cat([xyz, torch.rand(xyz.shape[0], 3, generator=g)], 1),
                gt_boxes=torch.stack(boxes), gt_labels=torch.tensor(labels))


def small_cfg(attention="Full", **kw):
    cfg = dict(type="ThreeDETR", class_names=CLASSES, in_channels=6, num_points=128, sa_radius=0.3,
               sa_num_samples=16, sa_channels=(32, 64),
               encoder=dict(type="AttentionBlock", attention=dict(type=attention), channels=64, ffn_channels=64,
                            num_layers=2, num_heads=4, pos_embed=None, attn_dropout=0.0, ffn_dropout=0.0),
               head=dict(type="ThreeDETRHead", num_queries=24, channels=64, ffn_channels=64, num_layers=2, num_heads=4,
                         dropout=0.0, matcher=dict(cost_class=1, cost_center=1, cost_giou=2),
                         loss_weights=dict(giou=1.0)))
    cfg.update(kw)
    return cfg


def test_hungarian_on_hand_made_costs():
    cost = np.array([[4.0, 1.0, 3.0],
                     [2.0, 0.0, 5.0],
                     [3.0, 2.0, 2.0]])
    rows, cols = hungarian_assign(cost)
    # greedy on the global minimum would take (1, 1) and end at 0 + 3 (row 0) ... = 7; optimum is 5
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [1, 0, 2]
    assert cost[rows, cols].sum() == 5.0
    # more queries than targets: every target gets exactly one query
    rows, cols = hungarian_assign(np.array([[5.0, 9.0], [1.0, 8.0], [7.0, 2.0]]))
    assert sorted(zip(cols.tolist(), rows.tolist())) == [(0, 1), (1, 2)]
    with pytest.raises(ValueError, match="NaN"):
        hungarian_assign(np.array([[np.nan]]))


def test_matcher_picks_the_right_queries():
    gt = torch.tensor([[0.0, 0, 0, 1, 1, 1, 0], [3.0, 0, 0, 2, 1, 1, 0]])
    boxes = torch.tensor([[[3.1, 0, 0, 2, 1, 1], [9.0, 9, 9, 1, 1, 1], [0.05, 0, 0, 1, 1, 1], [0.0, 0, 0, 0.2, 0.2, 0.2]]])
    probs = torch.full((1, 4, 3), 1 / 3)
    (q, g), = HungarianMatcher(cost_class=1, cost_center=1, cost_giou=2)(probs, boxes, [gt], [torch.tensor([0, 1])])
    assert dict(zip(g.tolist(), q.tolist())) == {0: 2, 1: 0}
    (q, g), = HungarianMatcher()(probs, boxes, [gt[:0]], [torch.zeros(0, dtype=torch.long)])
    assert q.numel() == 0 and g.numel() == 0


def test_shapes_losses_and_bad_input():
    torch.manual_seed(0)
    model = build(small_cfg(), MODELS)
    batch = collate([make_room(0), make_room(1, num_objects=2)])
    losses = model.loss(batch)
    assert {"loss_cls", "loss_center", "loss_size", "loss_giou"} <= set(losses)
    sum(v for k, v in losses.items() if k.startswith("loss")).backward()
    assert model.head.cls_head[0].weight.grad is not None
    model.eval()
    preds = model.predict(batch)
    assert len(preds) == 2 and preds[0]["boxes_3d"].shape[1] == 7
    bad = dict(batch, points=batch["points"][:, :5])
    with pytest.raises(ValueError, match="in_channels"):
        model.loss(bad)
    nan = batch["points"].clone()
    nan[3, 2] = float("nan")
    with pytest.raises(ValueError, match="row 3"):
        model.loss(dict(batch, points=nan))


def test_rotated_boxes_variant_runs():
    model = build(small_cfg(head=dict(type="ThreeDETRHead", num_queries=16, channels=64, ffn_channels=64, num_layers=1,
                                      num_heads=4, axis_aligned=False, num_angle_bins=12)), MODELS)
    room = make_room(2)
    room["gt_boxes"][:, 6] = torch.tensor([0.3, -2.0, 3.0, 1.0])
    losses = model.loss(collate([room]))
    assert "loss_angle_cls" in losses and torch.isfinite(losses["loss_angle_reg"])


def overfit(steps, attention="Full"):
    torch.manual_seed(0)
    model = build(small_cfg(attention), MODELS)
    batch = collate([make_room(0), make_room(1)])
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    for _ in range(steps):
        losses = model.loss(batch)
        opt.zero_grad()
        sum(v for k, v in losses.items() if k.startswith("loss")).backward()
        opt.step()
    model.eval()
    metric = BoxAP(CLASSES, (0.25, 0.5), "axis_aligned")
    metric.process(model.predict(batch), batch)
    return metric.evaluate()


def test_overfits_two_rooms():
    out = overfit(150)
    assert out["mAP_axis_aligned@0.25"] >= 0.8, out


@pytest.mark.slow
def test_overfits_two_rooms_long():
    out = overfit(400)
    assert out["mAP_axis_aligned@0.25"] >= 0.95 and out["mAP_axis_aligned@0.5"] >= 0.8, out


@pytest.mark.parametrize("attention", ["Local", "BigBird", "GHA"])
def test_every_attention_type_runs_in_encoder(attention):
    from lidar3d.config import Config

    cfg = Config(dict(model=small_cfg()))
    cfg.merge_from_dotlist([f"model.encoder.attention.type={attention}"])  # what --cfg-options does
    model = build(cfg.to_dict()["model"], MODELS)
    assert type(model.encoder.attention).__name__.lower().startswith(
        {"Local": "local", "BigBird": "bigbird", "GHA": "global"}[attention])
    losses = model.loss(collate([make_room(3)]))
    assert torch.isfinite(sum(v for k, v in losses.items() if k.startswith("loss")))


def test_intermediate_pooling_3detr_m():
    model = build(small_cfg(encoder_pooling=dict(num_points=64, radius=0.5, num_samples=8)), MODELS)
    xyz, feats = model.encode(collate([make_room(4), make_room(5)]))
    assert xyz.shape == (2, 64, 3) and feats.shape == (2, 64, 64)


def test_given_query_points_replace_fps_queries():
    torch.manual_seed(0)
    model = build(small_cfg(), MODELS)
    batch = collate([make_room(0), make_room(1)])
    xyz, feats = model.encode(batch)
    query = torch.stack([b[:, :3] for b in batch["gt_boxes"]])            # [2, 4, 3]: the object centres
    with torch.no_grad():                                                   # no offset: a box sits at its query
        model.head.center_head[-1].weight.zero_()
        model.head.center_head[-1].bias.zero_()
    out = model.head(xyz, feats, query_xyz=query)
    first = out["layers"][0]
    assert first["logits"].shape[:2] == (2, 4)
    assert torch.allclose(first["center"], query, atol=1e-5)
    losses = model.head.loss(xyz, feats, batch["gt_boxes"], batch["gt_labels"], query_xyz=query)
    assert torch.isfinite(losses["loss_center"])
    model.eval()
    assert len(model.head.predict(xyz, feats, query_xyz=query)) == 2
    with pytest.raises(ValueError, match="query_xyz"):
        model.head(xyz, feats, query_xyz=query[0])


def test_configs_train_with_the_scannet_recipe_losses():
    """The 3DETR configs weight the losses as 3DETR's ScanNet recipe: a GIoU loss (1) and no-object 0.25.

    3DETR's main.py defaults (GIoU 0) left the box overlap untrained by anything but the L1 terms.
    """
    import os

    from lidar3d.config import Config

    root = os.path.join(os.path.dirname(__file__), "..")
    cfg = Config.fromfile(os.path.join(root, "configs/3detr/3detr_simrooms_cpu.py")).to_dict()["model"]
    torch.manual_seed(0)
    model = build(cfg, MODELS)
    assert model.head.loss_weights["giou"] == 1.0
    assert float(model.head.class_weight[-1]) == 0.25
    losses = model.loss(collate([make_room(6)]))
    assert float(losses["loss_giou"].detach()) > 0


def _head_with_outputs(logits, boxes, **test_cfg):
    """A small head whose last decoder layer returns the given ``logits [1, Q, K+1]`` and ``boxes [1, Q, 7]``."""
    head = build(dict(type="ThreeDETRHead", in_channels=8, class_names=CLASSES, num_queries=logits.shape[1],
                      channels=16, ffn_channels=16, num_layers=1, test_cfg=test_cfg), HEADS)
    head.forward = lambda xyz, feats, query_xyz=None: dict(layers=[dict(logits=logits, boxes=boxes)])
    return head


def test_readout_follows_3detr_evaluation():
    """Objectness 1 - p(no object) ranks NMS and thresholds; empty boxes go; every class is proposed."""
    p = torch.tensor([[[0.7, 0.2, 0.1],     # box A: cube, objectness 0.9
                       [0.5, 0.3, 0.2],     # box B: overlaps A, same best class, objectness 0.8 -> suppressed
                       [0.1, 0.6, 0.3],     # box C: bench, overlaps A but another class -> kept
                       [0.25, 0.35, 0.4],   # box D: far away with no points inside -> dropped
                       [0.02, 0.01, 0.97]]])  # box E: objectness 0.03 < 0.05 -> dropped
    boxes = torch.tensor([[[0, 0, 0, 1, 1, 1, 0], [0.1, 0, 0, 1, 1, 1, 0], [0, 0.1, 0, 1, 1, 1, 0],
                           [9, 9, 0, 1, 1, 1, 0], [3, 0, 0, 1, 1, 1, 0]]], dtype=torch.float32)
    g = torch.Generator().manual_seed(0)
    cloud = torch.cat([(torch.rand(50, 3, generator=g) - 0.5) * 0.8, torch.tensor([[3.0, 0, 0]]).repeat(10, 1)])
    points = torch.cat([torch.zeros(60, 1), cloud], 1)
    xyz, feats = torch.zeros(1, 4, 3), torch.zeros(1, 4, 8)
    out = _head_with_outputs(p.log(), boxes).predict(xyz, feats, points=points)[0]
    # A and C, each once per class, scored p(class) x objectness, best first
    expect = sorted([(0.7 * 0.9, 0, 0.0), (0.2 * 0.9, 1, 0.0), (0.1 * 0.7, 0, 0.1), (0.6 * 0.7, 1, 0.1)], reverse=True)
    assert out["scores_3d"].tolist() == pytest.approx([e[0] for e in expect], abs=1e-6)
    assert out["labels_3d"].tolist() == [e[1] for e in expect]
    assert out["boxes_3d"][:, 1].tolist() == pytest.approx([e[2] for e in expect])
    # without points the empty box D stays; one box per query, scored by objectness
    out = _head_with_outputs(p.log(), boxes, per_class_proposal=False).predict(xyz, feats)[0]
    assert out["scores_3d"].tolist() == pytest.approx([0.9, 0.7, 0.6], abs=1e-6)
    assert out["labels_3d"].tolist() == [0, 1, 1]
    # when no box holds enough points, the most object-like one stays
    far = torch.cat([torch.zeros(5, 1), torch.full((5, 3), 50.0)], 1)
    out = _head_with_outputs(p.log(), boxes, per_class_proposal=False).predict(xyz, feats, points=far)[0]
    assert out["scores_3d"].tolist() == pytest.approx([0.9], abs=1e-6)
