"""Box ops: corners, points-in-boxes, rotated IoU vs shapely, GIoU, NMS vs brute force, coders."""
import math

import numpy as np
import pytest
import torch

from lidar3d.ops.boxes import (axis_aligned_giou_3d, axis_aligned_iou_3d, box_bev_corners, box_corners,
                               box_iou_3d, box_iou_bev, circle_nms, count_points_in_boxes,
                               decode_boxes_from_anchors, decode_boxes_from_grid, encode_boxes_to_anchors,
                               encode_boxes_to_grid, limit_period, nms_bev, points_in_boxes)


def random_boxes(n, seed, spread=4.0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    xyz = (torch.rand(n, 3, generator=g, dtype=dtype) - 0.5) * spread
    size = torch.rand(n, 3, generator=g, dtype=dtype) * 3 + 0.2
    yaw = (torch.rand(n, 1, generator=g, dtype=dtype) - 0.5) * 4 * math.pi
    return torch.cat([xyz, size, yaw], 1)


def shapely_polys(boxes):
    from shapely.geometry import Polygon
    return [Polygon(c) for c in box_bev_corners(boxes).numpy()]


def test_corners_geometry():
    box = torch.tensor([[1.0, 2.0, 3.0, 4.0, 2.0, 1.0, math.pi / 2]])
    c = box_bev_corners(box)[0]
    # yaw 90 deg: the box's x extent (4 m) lies along world y
    assert torch.allclose(c[:, 0].min(), torch.tensor(0.0), atol=1e-6)
    assert torch.allclose(c[:, 0].max(), torch.tensor(2.0), atol=1e-6)
    assert torch.allclose(c[:, 1].min(), torch.tensor(0.0), atol=1e-6)
    assert torch.allclose(c[:, 1].max(), torch.tensor(4.0), atol=1e-6)
    # counter-clockwise: positive shoelace area equal to dx * dy
    area = 0.5 * (c[:, 0] * c.roll(-1, 0)[:, 1] - c.roll(-1, 0)[:, 0] * c[:, 1]).sum()
    assert torch.isclose(area, torch.tensor(8.0), atol=1e-5)
    c3 = box_corners(box)[0]
    assert c3.shape == (8, 3)
    assert torch.allclose(c3[:4, 2], torch.tensor(2.5)) and torch.allclose(c3[4:, 2], torch.tensor(3.5))
    assert torch.allclose(c3.mean(0), box[0, :3], atol=1e-6)


def test_limit_period():
    a = torch.tensor([-7.0, -math.pi, 0.0, math.pi, 7.0])
    w = limit_period(a)
    assert (w >= -math.pi).all() and (w < math.pi).all()
    assert torch.allclose(torch.sin(w), torch.sin(a), atol=1e-6) and torch.allclose(torch.cos(w), torch.cos(a), atol=1e-6)


def test_points_in_boxes_vs_shapely_and_height():
    from shapely.geometry import Point
    boxes = random_boxes(6, 0).float()
    g = torch.Generator().manual_seed(1)
    pts = (torch.rand(400, 3, generator=g) - 0.5) * 6
    inside = points_in_boxes(pts, boxes)
    assert inside.shape == (400, 6) and inside.dtype == torch.bool
    polys = shapely_polys(boxes.double())
    for j, poly in enumerate(polys):
        zlo = boxes[j, 2] - boxes[j, 5] / 2
        zhi = boxes[j, 2] + boxes[j, 5] / 2
        ref = np.array([poly.contains(Point(p[0], p[1])) and zlo <= p[2] <= zhi for p in pts.tolist()])
        # points within 1e-4 m of a face may go either way
        near = np.array([poly.exterior.distance(Point(p[0], p[1])) < 1e-4 for p in pts.tolist()])
        assert (inside[:, j].numpy() == ref)[~near].all()
    assert count_points_in_boxes(pts, boxes).tolist() == inside.sum(0).tolist()
    assert inside.sum() > 0


def test_points_in_boxes_chunking_and_empty():
    boxes = random_boxes(5, 3).float()
    pts = (torch.rand(1000, 3) - 0.5) * 6
    assert torch.equal(points_in_boxes(pts, boxes, chunk=7), points_in_boxes(pts, boxes))
    assert points_in_boxes(pts[:0], boxes).shape == (0, 5)
    assert points_in_boxes(pts, boxes[:0]).shape == (1000, 0)
    with pytest.raises(ValueError, match="boxes"):
        points_in_boxes(pts, boxes[:, :5])


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_bev_iou_vs_shapely(dtype):
    a = random_boxes(20, 10, dtype=torch.float64)
    b = random_boxes(15, 11, dtype=torch.float64)
    pa, pb = shapely_polys(a), shapely_polys(b)
    ref = np.array([[p.intersection(q).area / p.union(q).area for q in pb] for p in pa])
    assert (ref > 0.05).sum() > 10  # the random sets really overlap
    iou = box_iou_bev(a.to(dtype), b.to(dtype))
    tol = 1e-9 if dtype == torch.float64 else 2e-5
    np.testing.assert_allclose(iou.double().numpy(), ref, atol=tol)


def test_bev_iou_special_cases():
    a = random_boxes(12, 5)
    np.testing.assert_allclose(box_iou_bev(a, a).diagonal().numpy(), 1.0, atol=1e-9)
    np.testing.assert_allclose(box_iou_bev(a, a, aligned=True).numpy(), 1.0, atol=1e-9)
    far = a.clone()
    far[:, 0] += 100.0
    assert (box_iou_bev(a, far) == 0).all()
    # same rectangle rotated by 180 deg, and a box fully inside another, and edge-touching boxes
    big = torch.tensor([[0.0, 0.0, 0.0, 4.0, 2.0, 1.0, 0.3]])
    flipped = big.clone()
    flipped[0, 6] += math.pi
    small = torch.tensor([[0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.3]])
    touch = torch.tensor([[4.0, 0.0, 0.0, 4.0, 2.0, 1.0, 0.0]])
    assert torch.isclose(box_iou_bev(big, flipped)[0, 0], torch.tensor(1.0, dtype=big.dtype), atol=1e-6)
    assert torch.isclose(box_iou_bev(big, small)[0, 0], torch.tensor(0.25, dtype=big.dtype), atol=1e-6)
    assert box_iou_bev(big.clone().index_fill_(1, torch.tensor([6]), 0.0), touch)[0, 0].abs() < 1e-6
    assert box_iou_bev(a[:0], a).shape == (0, 12)


def test_bev_iou_far_from_origin_float32():
    a = random_boxes(10, 7).float()
    b = a.clone()
    b[:, :2] += 0.3
    ref = box_iou_bev(a.double(), b.double())
    a[:, :2] += 60.0
    b[:, :2] += 60.0
    np.testing.assert_allclose(box_iou_bev(a, b).double().numpy(), ref.numpy(), atol=5e-5)


def test_iou_3d_vs_shapely_times_height():
    a = random_boxes(10, 20)
    b = random_boxes(9, 21)
    pa, pb = shapely_polys(a), shapely_polys(b)
    ref = np.zeros((10, 9))
    for i in range(10):
        for j in range(9):
            h = min(a[i, 2] + a[i, 5] / 2, b[j, 2] + b[j, 5] / 2) - max(a[i, 2] - a[i, 5] / 2, b[j, 2] - b[j, 5] / 2)
            inter = pa[i].intersection(pb[j]).area * max(float(h), 0.0)
            ref[i, j] = inter / (float(a[i, 3:6].prod()) + float(b[j, 3:6].prod()) - inter)
    np.testing.assert_allclose(box_iou_3d(a, b).numpy(), ref, atol=1e-9)
    np.testing.assert_allclose(box_iou_3d(a, a).diagonal().numpy(), 1.0, atol=1e-9)


def test_axis_aligned_iou_and_giou():
    a = random_boxes(8, 30)
    b = random_boxes(7, 31)
    a[:, 6] = 0
    b[:, 6] = 0
    np.testing.assert_allclose(axis_aligned_iou_3d(a, b).numpy(), box_iou_3d(a, b).numpy(), atol=1e-9)
    giou = axis_aligned_giou_3d(a, b)
    assert (giou <= axis_aligned_iou_3d(a, b) + 1e-12).all() and (giou >= -1).all()
    np.testing.assert_allclose(axis_aligned_giou_3d(a, a, pairwise=False).numpy(), 1.0, atol=1e-12)
    # disjoint: IoU 0 and GIoU negative, approaching -1 as they separate
    far = a.clone()
    far[:, 0] += 50
    assert (axis_aligned_iou_3d(a, far, pairwise=False) == 0).all()
    g = axis_aligned_giou_3d(a, far, pairwise=False)
    assert (g < -0.8).all()
    # differentiable, also for disjoint boxes (that is the point of GIoU)
    x = far.clone().requires_grad_(True)
    axis_aligned_giou_3d(a, x, pairwise=False).sum().backward()
    assert torch.isfinite(x.grad).all() and x.grad[:, 0].abs().sum() > 0
    xx = a[:, :6].clone().requires_grad_(True)
    torch.autograd.gradcheck(lambda t: axis_aligned_giou_3d(t, b[:, :6] * 0.9 + 0.1), (xx,))


def brute_force_nms(boxes, scores, thr, overlap_fn):
    order = sorted(range(len(scores)), key=lambda i: -float(scores[i]))
    keep = []
    for i in order:
        if all(overlap_fn(boxes[k], boxes[i]) <= thr for k in keep):
            keep.append(i)
    return keep


def test_nms_bev_vs_brute_force():
    from shapely.geometry import Polygon
    boxes = random_boxes(60, 40, spread=6.0)
    scores = torch.rand(60, generator=torch.Generator().manual_seed(41), dtype=torch.float64)
    polys = [Polygon(c) for c in box_bev_corners(boxes).numpy()]

    def iou(p, q):
        return p.intersection(q).area / p.union(q).area
    ref = brute_force_nms(polys, scores, 0.2, iou)
    keep = nms_bev(boxes, scores, 0.2)
    assert keep.tolist() == ref
    assert 5 < len(ref) < 60
    assert nms_bev(boxes, scores, 0.2, post_max_size=3).tolist() == ref[:3]
    # pre_max_size keeps only the top candidates
    assert set(nms_bev(boxes, scores, 0.2, pre_max_size=10).tolist()) <= set(scores.argsort(descending=True)[:10].tolist())
    # class-aware: a box only suppresses its own class
    labels = torch.arange(60) % 2
    keep_lab = nms_bev(boxes, scores, 0.2, labels=labels)
    for c in (0, 1):
        idx = (labels == c).nonzero().flatten()
        sub = nms_bev(boxes[idx], scores[idx], 0.2)
        assert sorted(idx[sub].tolist()) == sorted(k for k in keep_lab.tolist() if labels[k] == c)
    assert nms_bev(boxes[:0], scores[:0], 0.2).numel() == 0


def test_circle_nms_vs_brute_force():
    g = torch.Generator().manual_seed(50)
    centers = torch.rand(80, 2, generator=g) * 10
    scores = torch.rand(80, generator=g)

    def dist(p, q):  # overlap = 1 when within radius
        return 1.0 if float(torch.dist(p, q)) <= 1.0 else 0.0
    ref = brute_force_nms(list(centers), scores, 0.5, dist)
    assert circle_nms(centers, scores, radius=1.0).tolist() == ref


def test_chain_nms_exact():
    # a chain where each box only overlaps its neighbours: greedy keeps every other box
    boxes = torch.tensor([[i * 1.5, 0, 0, 2.0, 1.0, 1.0, 0.0] for i in range(9)])
    scores = torch.linspace(1.0, 0.1, 9)
    assert nms_bev(boxes, scores, 0.1).tolist() == [0, 2, 4, 6, 8]


def test_grid_coder_roundtrip():
    boxes = random_boxes(10, 60).float()
    boxes[:, 6] = limit_period(boxes[:, 6])
    boxes = torch.cat([boxes, torch.randn(10, 2)], 1)  # velocity columns are carried along
    cells, t = encode_boxes_to_grid(boxes, (-5.0, -5.0), (0.4, 0.4))
    assert t.shape == (10, 10) and (t[:, :2] >= 0).all() and (t[:, :2] < 1).all()
    assert torch.equal(cells, torch.floor((boxes[:, :2] + 5.0) / 0.4).long())
    dec = decode_boxes_from_grid(cells, t, (-5.0, -5.0), (0.4, 0.4))
    assert torch.allclose(dec, boxes, atol=1e-5)


def test_anchor_coder_roundtrip():
    boxes = random_boxes(10, 70)
    anchors = random_boxes(10, 71)
    d = encode_boxes_to_anchors(boxes, anchors)
    assert torch.allclose(decode_boxes_from_anchors(d, anchors), boxes, atol=1e-9)
    assert torch.allclose(encode_boxes_to_anchors(anchors, anchors), torch.zeros_like(anchors), atol=1e-12)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu():
    a, b = random_boxes(30, 80).float(), random_boxes(20, 81).float()
    assert torch.allclose(box_iou_bev(a.cuda(), b.cuda()).cpu(), box_iou_bev(a, b), atol=1e-5)
    s = torch.rand(30)
    assert nms_bev(a.cuda(), s.cuda(), 0.3).cpu().tolist() == nms_bev(a, s, 0.3).tolist()


def test_bev_intersection_skips_only_pairs_that_cannot_meet():
    """The circumscribed-circle prefilter gives exactly the clipping of every pair: random boxes
    (most pairs far apart) and boxes placed so that only their corners reach each other."""
    from lidar3d.ops.boxes import _bev_intersection, _clipped_intersection, _pairwise_or_aligned

    g = torch.Generator().manual_seed(3)
    n = 120
    spread = torch.cat([torch.rand(n, 2, generator=g) * 30, torch.zeros(n, 1), torch.rand(n, 3, generator=g) * 3 + 0.5,
                        torch.rand(n, 1, generator=g) * 6.3], 1)
    a, b = _pairwise_or_aligned(spread, spread, False)
    full = _clipped_intersection(a, b)
    assert torch.equal(_bev_intersection(a, b), full) and 0 < int((full > 0).sum()) < n * n // 4
    # two unit squares rotated 45 degrees, corners facing along x: they overlap while the centre
    # distance is below sqrt(2) (the sum of the two circumradii), and are disjoint beyond it
    gaps = torch.tensor([1.40, 1.41, 1.4142, 1.4143, 1.42, 1.5])
    sq = torch.tensor([0.0, 0.0, 0.0, 1.0, 1.0, 1.0, math.pi / 4])
    left = sq.expand(len(gaps), 7).clone()
    right = left.clone()
    right[:, 0] = gaps
    inter = _bev_intersection(left, right)
    assert torch.equal(inter, _clipped_intersection(left, right))
    assert (inter[:3] > 0).all() and (inter[4:] == 0).all()
