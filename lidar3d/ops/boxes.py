"""3D box operations in pure torch: corners, points-in-boxes, rotated BEV / 3D IoU, GIoU, NMS, box coders.

Box convention (docs/architecture.md): ``(x, y, z, dx, dy, dz, yaw)`` in metres and radians; ``(x, y, z)`` is the
gravity centre, ``(dx, dy, dz)`` the full extents along the box's own axes, ``yaw`` counter-clockwise
about +z from +x. Extra trailing columns (e.g. velocity ``vx, vy``) are carried along and ignored.

Rotated IoU is computed for all box pairs at once: the intersection of two rectangles is a convex
polygon whose vertices are among the 4 + 4 corners lying inside the other box and the 16 edge-edge
crossings. The valid candidates are sorted by angle around their mean and the polygon area follows from
the shoelace formula. Everything is tensor ops (no loop over boxes), so it runs on CPU and CUDA and is
differentiable almost everywhere.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import torch

__all__ = [
    "limit_period", "box_bev_corners", "box_corners", "points_in_boxes", "count_points_in_boxes",
    "box_iou_bev", "box_iou_3d", "axis_aligned_iou_3d", "axis_aligned_giou_3d", "nms_bev", "circle_nms",
    "greedy_suppression", "encode_boxes_to_grid", "decode_boxes_from_grid", "encode_boxes_to_anchors",
    "decode_boxes_from_anchors",
]

# Pairs of boxes processed at once by the pairwise IoU (bounds memory: ~24 candidate points per pair).
_PAIR_CHUNK = 1 << 18
_EPS = 1e-6


def _check_boxes(boxes: torch.Tensor, name: str, min_cols: int = 7) -> None:
    if not isinstance(boxes, torch.Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(boxes).__name__}")
    if boxes.dim() < 1 or boxes.shape[-1] < min_cols:
        raise ValueError(f"{name} must have shape [..., >={min_cols}] (x, y, z, dx, dy, dz, yaw), "
                         f"got {tuple(boxes.shape)}")


def limit_period(angle: torch.Tensor, offset: float = 0.5, period: float = 2 * math.pi) -> torch.Tensor:
    """Wrap ``angle`` into ``[-offset * period, (1 - offset) * period)`` (default ``[-pi, pi)``)."""
    return angle - torch.floor(angle / period + offset) * period


def box_bev_corners(boxes: torch.Tensor) -> torch.Tensor:
    """Bird's-eye-view corners ``[..., 4, 2]`` (counter-clockwise) of boxes ``[..., 7+]``."""
    _check_boxes(boxes, "boxes")
    cx, cy = boxes[..., 0], boxes[..., 1]
    hx, hy = boxes[..., 3] / 2, boxes[..., 4] / 2
    cos, sin = torch.cos(boxes[..., 6]), torch.sin(boxes[..., 6])
    # Local corners in CCW order: (+,+) -> (-,+) -> (-,-) -> (+,-) ... rotated into the world frame.
    sx = boxes.new_tensor([1.0, -1.0, -1.0, 1.0])
    sy = boxes.new_tensor([1.0, 1.0, -1.0, -1.0])
    lx = hx[..., None] * sx
    ly = hy[..., None] * sy
    x = cx[..., None] + lx * cos[..., None] - ly * sin[..., None]
    y = cy[..., None] + lx * sin[..., None] + ly * cos[..., None]
    return torch.stack([x, y], dim=-1)


def box_corners(boxes: torch.Tensor) -> torch.Tensor:
    """3D corners ``[..., 8, 3]`` of boxes ``[..., 7+]``: the 4 BEV corners (CCW) at the bottom, then at the top."""
    bev = box_bev_corners(boxes)
    zb = (boxes[..., 2] - boxes[..., 5] / 2)[..., None, None].expand(*bev.shape[:-1], 1)
    zt = (boxes[..., 2] + boxes[..., 5] / 2)[..., None, None].expand(*bev.shape[:-1], 1)
    return torch.cat([torch.cat([bev, zb], dim=-1), torch.cat([bev, zt], dim=-1)], dim=-2)


def points_in_boxes(points: torch.Tensor, boxes: torch.Tensor, margin: float = 0.0,
                    chunk: int = 1 << 22) -> torch.Tensor:
    """Which points lie in which boxes: ``bool [N, M]`` for ``points [N, 3+]`` and ``boxes [M, 7+]``.

    A point on the surface counts as inside; ``margin`` (metres) enlarges every box on each side.
    Work is chunked over points so that at most ``chunk`` point-box pairs are materialised at once.
    """
    _check_boxes(boxes, "boxes")
    if points.dim() != 2 or points.shape[1] < 3:
        raise ValueError(f"points must have shape [N, >=3], got {tuple(points.shape)}")
    n, m = points.shape[0], boxes.shape[0]
    out = torch.zeros(n, m, dtype=torch.bool, device=points.device)
    if n == 0 or m == 0:
        return out
    boxes = boxes.to(points.dtype)
    cos, sin = torch.cos(boxes[:, 6]), torch.sin(boxes[:, 6])
    half = boxes[:, 3:6] / 2 + margin
    step = max(1, chunk // m)
    for s in range(0, n, step):  # chunks of points (bounded memory), not a loop over points
        d = points[s:s + step, None, :3] - boxes[None, :, :3]  # [n, M, 3]
        lx = d[..., 0] * cos + d[..., 1] * sin
        ly = -d[..., 0] * sin + d[..., 1] * cos
        out[s:s + step] = (lx.abs() <= half[:, 0]) & (ly.abs() <= half[:, 1]) & (d[..., 2].abs() <= half[:, 2])
    return out


def count_points_in_boxes(points: torch.Tensor, boxes: torch.Tensor, margin: float = 0.0) -> torch.Tensor:
    """Number of points in each box: ``int64 [M]``."""
    return points_in_boxes(points, boxes, margin).sum(0)


def _cross2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _inside_convex(pts: torch.Tensor, poly: torch.Tensor, tol: torch.Tensor) -> torch.Tensor:
    """``pts [P, K, 2]`` inside CCW convex ``poly [P, 4, 2]`` (within ``tol [P]``): bool ``[P, K]``."""
    edges = poly.roll(-1, dims=1) - poly  # [P, 4, 2]
    rel = pts[:, :, None, :] - poly[:, None, :, :]  # [P, K, 4, 2]
    cross = _cross2(edges[:, None].expand_as(rel), rel)  # [P, K, 4]
    edge_len = edges.norm(dim=-1).clamp_min(_EPS)[:, None, :]
    return (cross / edge_len >= -tol[:, None, None]).all(dim=-1)


def _rect_intersection_area(ca: torch.Tensor, cb: torch.Tensor) -> torch.Tensor:
    """Area of the intersection of CCW rectangles ``ca, cb [P, 4, 2]``: ``[P]``."""
    p = ca.shape[0]
    scale = torch.maximum(ca.abs().amax(dim=(1, 2)), cb.abs().amax(dim=(1, 2))).clamp_min(1.0)
    tol = 1e-5 * scale
    a_in_b = _inside_convex(ca, cb, tol)  # [P, 4]
    b_in_a = _inside_convex(cb, ca, tol)
    da = ca.roll(-1, dims=1) - ca  # [P, 4, 2] edge vectors
    db = cb.roll(-1, dims=1) - cb
    da_, db_ = da[:, :, None, :], db[:, None, :, :]  # [P, 4, 1, 2], [P, 1, 4, 2]
    ab = cb[:, None, :, :] - ca[:, :, None, :]  # [P, 4, 4, 2] from edge start of a to edge start of b
    denom = _cross2(da_.expand_as(ab), db_.expand_as(ab))
    safe = torch.where(denom.abs() > _EPS * scale[:, None, None] ** 2, denom, torch.ones_like(denom))
    t = _cross2(ab, db_.expand_as(ab)) / safe
    u = _cross2(ab, da_.expand_as(ab)) / safe
    ttol = 1e-6
    cross_ok = (denom.abs() > _EPS * scale[:, None, None] ** 2) & (t >= -ttol) & (t <= 1 + ttol) \
        & (u >= -ttol) & (u <= 1 + ttol)
    cross_pts = ca[:, :, None, :] + t[..., None] * da_  # [P, 4, 4, 2]
    pts = torch.cat([ca, cb, cross_pts.reshape(p, 16, 2)], dim=1)  # [P, 24, 2]
    valid = torch.cat([a_in_b, b_in_a, cross_ok.reshape(p, 16)], dim=1)  # [P, 24]
    count = valid.sum(1)
    vf = valid.to(pts.dtype)[..., None]
    centre = (pts * vf).sum(1) / count.clamp_min(1)[:, None].to(pts.dtype)
    rel = pts - centre[:, None, :]
    ang = torch.atan2(rel[..., 1], rel[..., 0])
    ang = torch.where(valid, ang, torch.full_like(ang, 10.0))  # invalid candidates sort last
    order = ang.argsort(dim=1)
    rel = rel.gather(1, order[..., None].expand_as(rel))
    valid = valid.gather(1, order)
    # Invalid slots repeat the first vertex: their shoelace terms vanish, leaving the polygon's area.
    rel = torch.where(valid[..., None], rel, rel[:, :1, :].expand_as(rel))
    area = 0.5 * _cross2(rel, rel.roll(-1, dims=1)).sum(1)
    return torch.where(count >= 3, area.clamp_min(0.0), torch.zeros_like(area))


def _pairwise_or_aligned(a: torch.Tensor, b: torch.Tensor, aligned: bool) -> Tuple[torch.Tensor, torch.Tensor]:
    if aligned:
        if a.shape[0] != b.shape[0]:
            raise ValueError(f"aligned IoU needs the same number of boxes, got {a.shape[0]} and {b.shape[0]}")
        return a, b
    n, m = a.shape[0], b.shape[0]
    return (a[:, None, :].expand(n, m, a.shape[1]).reshape(n * m, a.shape[1]),
            b[None, :, :].expand(n, m, b.shape[1]).reshape(n * m, b.shape[1]))


def _bev_intersection(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """BEV intersection area for aligned box lists ``a, b [P, 7+]`` -> ``[P]`` (chunked).

    Only pairs whose circumscribed circles meet can overlap; the polygon clipping runs on those
    alone (in NMS most of the N x N pairs are far apart: 500 boxes over a KITTI frame took 0.8 s
    with every pair clipped), the others are exactly 0.
    """
    reach = 0.5 * (torch.hypot(a[:, 3], a[:, 4]) + torch.hypot(b[:, 3], b[:, 4]))
    near = torch.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) <= reach * (1 + 1e-5) + 1e-6
    if not bool(near.all()):
        rows = near.nonzero().squeeze(1)
        out = a.new_zeros(a.shape[0])
        if rows.numel():
            out[rows] = _clipped_intersection(a.index_select(0, rows), b.index_select(0, rows))
        return out
    return _clipped_intersection(a, b)


def _clipped_intersection(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """:func:`_bev_intersection` by polygon clipping of every pair."""
    out = []
    for s in range(0, a.shape[0], _PAIR_CHUNK):
        aa, bb = a[s:s + _PAIR_CHUNK], b[s:s + _PAIR_CHUNK]
        # Work relative to box a's centre: keeps float32 precise far from the sensor.
        origin = aa[:, :2].clone()
        aa = torch.cat([aa[:, :2] - origin, aa[:, 2:7]], dim=1)
        bb = torch.cat([bb[:, :2] - origin, bb[:, 2:7]], dim=1)
        out.append(_rect_intersection_area(box_bev_corners(aa), box_bev_corners(bb)))
    return torch.cat(out) if out else a.new_zeros(0)


def box_iou_bev(a: torch.Tensor, b: torch.Tensor, aligned: bool = False) -> torch.Tensor:
    """Rotated bird's-eye-view IoU: ``[N, M]`` for boxes ``a [N, 7+]`` and ``b [M, 7+]`` (``[N]`` if aligned)."""
    _check_boxes(a, "a")
    _check_boxes(b, "b")
    n, m = a.shape[0], b.shape[0]
    pa, pb = _pairwise_or_aligned(a, b.to(a.dtype), aligned)
    inter = _bev_intersection(pa, pb)
    union = pa[:, 3] * pa[:, 4] + pb[:, 3] * pb[:, 4] - inter
    iou = inter / union.clamp_min(_EPS)
    return iou if aligned else iou.reshape(n, m)


def box_iou_3d(a: torch.Tensor, b: torch.Tensor, aligned: bool = False) -> torch.Tensor:
    """Rotated 3D IoU (yaw about z): ``[N, M]`` for ``a [N, 7+]``, ``b [M, 7+]`` (``[N]`` if aligned)."""
    _check_boxes(a, "a")
    _check_boxes(b, "b")
    n, m = a.shape[0], b.shape[0]
    pa, pb = _pairwise_or_aligned(a, b.to(a.dtype), aligned)
    inter_bev = _bev_intersection(pa, pb)
    top = torch.minimum(pa[:, 2] + pa[:, 5] / 2, pb[:, 2] + pb[:, 5] / 2)
    bottom = torch.maximum(pa[:, 2] - pa[:, 5] / 2, pb[:, 2] - pb[:, 5] / 2)
    inter = inter_bev * (top - bottom).clamp_min(0.0)
    union = pa[:, 3:6].prod(1) + pb[:, 3:6].prod(1) - inter
    iou = inter / union.clamp_min(_EPS)
    return iou if aligned else iou.reshape(n, m)


def _axis_aligned_terms(a: torch.Tensor, b: torch.Tensor, pairwise: bool):
    if a.shape[-1] < 6 or b.shape[-1] < 6:
        raise ValueError(f"axis-aligned boxes need >= 6 columns (x, y, z, dx, dy, dz), "
                         f"got {tuple(a.shape)} and {tuple(b.shape)}")
    if pairwise:
        a, b = a[:, None, :], b[None, :, :]
    elif a.shape != b.shape and a.shape[:-1] != b.shape[:-1]:
        raise ValueError(f"element-wise IoU needs matching shapes, got {tuple(a.shape)} and {tuple(b.shape)}")
    a_min, a_max = a[..., :3] - a[..., 3:6] / 2, a[..., :3] + a[..., 3:6] / 2
    b_min, b_max = b[..., :3] - b[..., 3:6] / 2, b[..., :3] + b[..., 3:6] / 2
    inter = (torch.minimum(a_max, b_max) - torch.maximum(a_min, b_min)).clamp_min(0).prod(-1)
    vol_a = a[..., 3:6].clamp_min(0).prod(-1)
    vol_b = b[..., 3:6].clamp_min(0).prod(-1)
    union = vol_a + vol_b - inter
    hull = (torch.maximum(a_max, b_max) - torch.minimum(a_min, b_min)).clamp_min(0).prod(-1)
    return inter, union, hull


def axis_aligned_iou_3d(a: torch.Tensor, b: torch.Tensor, pairwise: bool = True) -> torch.Tensor:
    """Axis-aligned 3D IoU (yaw ignored), differentiable: ``[N, M]`` (pairwise) or ``[...]`` (element-wise)."""
    inter, union, _ = _axis_aligned_terms(a, b, pairwise)
    return inter / union.clamp_min(_EPS)


def axis_aligned_giou_3d(a: torch.Tensor, b: torch.Tensor, pairwise: bool = True) -> torch.Tensor:
    """Generalised IoU of axis-aligned 3D boxes, in ``[-1, 1]``, differentiable (3DETR's matching cost/loss).

    ``GIoU = IoU - (hull - union) / hull`` with ``hull`` the smallest axis-aligned box enclosing both.
    """
    inter, union, hull = _axis_aligned_terms(a, b, pairwise)
    iou = inter / union.clamp_min(_EPS)
    return iou - (hull - union) / hull.clamp_min(_EPS)


def greedy_suppression(suppresses: torch.Tensor) -> torch.Tensor:
    """Exact greedy NMS on a score-sorted boolean matrix: ``keep bool [N]``.

    ``suppresses[i, j]`` (only ``i < j`` is read) says that box ``i`` suppresses box ``j`` when ``i`` is kept.
    Greedy NMS is the unique solution of ``keep[j] = not any(keep[i] and suppresses[i, j] for i < j)``;
    iterating that equation from ``keep = all True`` fixes at least one more leading entry per round, so
    it reaches the greedy answer in (chain depth + 1) vectorised rounds, typically a handful.
    """
    n = suppresses.shape[0]
    if n == 0:
        return torch.zeros(0, dtype=torch.bool, device=suppresses.device)
    s = torch.triu(suppresses, diagonal=1).to(torch.float32)
    keep = torch.ones(n, dtype=torch.bool, device=suppresses.device)
    for _ in range(n):
        new = (keep.to(torch.float32) @ s) == 0
        if torch.equal(new, keep):
            break
        keep = new
    return keep


def _sorted_candidates(scores: torch.Tensor, pre_max_size: Optional[int]) -> torch.Tensor:
    order = scores.argsort(descending=True)
    if pre_max_size is not None:
        order = order[:pre_max_size]
    return order


def nms_bev(boxes: torch.Tensor, scores: torch.Tensor, iou_threshold: float,
            labels: Optional[torch.Tensor] = None, pre_max_size: Optional[int] = None,
            post_max_size: Optional[int] = None) -> torch.Tensor:
    """Rotated BEV NMS. Returns indices ``int64 [K]`` into ``boxes`` of the kept boxes, by decreasing score.

    A box is dropped when a higher-scoring kept box overlaps it with BEV IoU ``> iou_threshold``. With
    ``labels``, only boxes of the same label suppress each other (class-aware NMS).
    """
    _check_boxes(boxes, "boxes")
    if scores.shape != boxes.shape[:1]:
        raise ValueError(f"scores must have shape [{boxes.shape[0]}], got {tuple(scores.shape)}")
    order = _sorted_candidates(scores, pre_max_size)
    b = boxes[order]
    sup = box_iou_bev(b, b) > iou_threshold
    if labels is not None:
        lab = labels[order]
        sup &= lab[:, None] == lab[None, :]
    keep = order[greedy_suppression(sup)]
    return keep[:post_max_size] if post_max_size is not None else keep


def circle_nms(centers: torch.Tensor, scores: torch.Tensor, radius: float,
               labels: Optional[torch.Tensor] = None, pre_max_size: Optional[int] = None,
               post_max_size: Optional[int] = None) -> torch.Tensor:
    """Centre-distance NMS (CenterPoint): drop a box whose BEV centre lies within ``radius`` metres of a
    higher-scoring kept box. ``centers [N, 2+]`` (boxes are fine: only x, y are read).

    Note: the original CenterPoint code compares the *squared* distance with its ``min_radius``; here
    ``radius`` is a plain distance in metres. Returns kept indices by decreasing score.
    """
    if scores.shape != centers.shape[:1]:
        raise ValueError(f"scores must have shape [{centers.shape[0]}], got {tuple(scores.shape)}")
    order = _sorted_candidates(scores, pre_max_size)
    c = centers[order, :2]
    sup = torch.cdist(c, c) <= radius
    if labels is not None:
        lab = labels[order]
        sup &= lab[:, None] == lab[None, :]
    keep = order[greedy_suppression(sup)]
    return keep[:post_max_size] if post_max_size is not None else keep


def encode_boxes_to_grid(boxes: torch.Tensor, grid_origin, cell_size) -> Tuple[torch.Tensor, torch.Tensor]:
    """CenterPoint regression targets of boxes ``[M, 7 + V]`` on a BEV grid.

    ``grid_origin`` (x, y of the grid's corner, metres) and ``cell_size`` (metres per cell, x and y).
    Returns ``cells int64 [M, 2]`` (ix, iy of the cell holding each centre) and
    ``targets [M, 8 + V]`` = (offset_x, offset_y in cells, z, log dx, log dy, log dz, sin yaw, cos yaw, extras).
    """
    _check_boxes(boxes, "boxes")
    origin = boxes.new_tensor(grid_origin)[:2]
    size = boxes.new_tensor(cell_size)[:2]
    cont = (boxes[:, :2] - origin) / size
    cells = torch.floor(cont)
    targets = torch.cat([cont - cells, boxes[:, 2:3], torch.log(boxes[:, 3:6].clamp_min(_EPS)),
                         torch.sin(boxes[:, 6:7]), torch.cos(boxes[:, 6:7]), boxes[:, 7:]], dim=1)
    return cells.long(), targets


def decode_boxes_from_grid(cells: torch.Tensor, targets: torch.Tensor, grid_origin, cell_size) -> torch.Tensor:
    """Inverse of :func:`encode_boxes_to_grid`: ``cells [..., 2]`` + ``targets [..., 8 + V]`` -> boxes ``[..., 7 + V]``."""
    origin = targets.new_tensor(grid_origin)[:2]
    size = targets.new_tensor(cell_size)[:2]
    xy = (cells.to(targets.dtype) + targets[..., 0:2]) * size + origin
    yaw = torch.atan2(targets[..., 6:7], targets[..., 7:8])
    return torch.cat([xy, targets[..., 2:3], torch.exp(targets[..., 3:6]), yaw, targets[..., 8:]], dim=-1)


def encode_boxes_to_anchors(boxes: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """SECOND residual encoding of boxes relative to anchors (both ``[..., 7 + V]``): ``deltas [..., 7 + V]``.

    ``dx, dy`` are divided by the anchor's BEV diagonal, ``dz`` by its height, sizes are log-ratios and
    the angle is the plain difference; extra columns are differences.
    """
    diag = torch.sqrt(anchors[..., 3] ** 2 + anchors[..., 4] ** 2)
    d = [(boxes[..., 0] - anchors[..., 0]) / diag, (boxes[..., 1] - anchors[..., 1]) / diag,
         (boxes[..., 2] - anchors[..., 2]) / anchors[..., 5]]
    sizes = torch.log(boxes[..., 3:6].clamp_min(_EPS) / anchors[..., 3:6])
    return torch.cat([torch.stack(d, -1), sizes, boxes[..., 6:7] - anchors[..., 6:7],
                      boxes[..., 7:] - anchors[..., 7:]], dim=-1)


def decode_boxes_from_anchors(deltas: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`encode_boxes_to_anchors`."""
    diag = torch.sqrt(anchors[..., 3] ** 2 + anchors[..., 4] ** 2)
    xyz = torch.stack([deltas[..., 0] * diag + anchors[..., 0], deltas[..., 1] * diag + anchors[..., 1],
                       deltas[..., 2] * anchors[..., 5] + anchors[..., 2]], -1)
    return torch.cat([xyz, torch.exp(deltas[..., 3:6]) * anchors[..., 3:6], deltas[..., 6:7] + anchors[..., 6:7],
                      deltas[..., 7:] + anchors[..., 7:]], dim=-1)
