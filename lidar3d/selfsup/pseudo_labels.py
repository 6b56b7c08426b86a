"""Pseudo-labels for a 2D laser from image person boxes and a calibrated camera (thesis 5.3).

Pipeline, all vectorised over boxes and points:

1. :func:`select_boxes` keeps boxes with score > T_c, aspect ratio w/h < T_AR and overlap ratio
   (intersection / own area) with every other box < T_o.
2. :func:`~lidar3d.selfsup.cameras.project_points` projects laser points into the image with the intrinsics ``K`` and the
   extrinsics ``T_cam_from_laser``.
3. :func:`estimate_centers`: for each kept box, the points that land in its bottom half are split by
   a 2-means on range; the near cluster's mean starts a mean shift with a circular kernel (0.5 m)
   whose result is the person centre.
4. :func:`background_mask`: points inside the camera's view that fall in no box (kept or not, each
   widened by 10 %) are negatives. Points the camera cannot see are neither positive nor negative.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import torch

from .cameras import PinholeCamera


@dataclass
class PseudoLabelConfig:
    score_thresh: float = 0.75      # T_c
    max_aspect_ratio: float = 0.45  # T_AR, width / height
    max_overlap: float = 0.4        # T_o, intersection / own area
    kmeans_iters: int = 10
    meanshift_radius: float = 0.5   # metres
    meanshift_iters: int = 20
    background_widen: float = 0.1   # widen every box by this fraction of its width for negatives
    min_points: int = 1             # points needed in a box's bottom half to estimate a centre
    # Plausible person heights (m): the box's pixel height and the centre's depth imply the height of
    # what the box holds; outside this range the cluster is background seen through the box (a wall
    # behind the person's legs, say), not the person. None disables this check (the thesis had none).
    person_height_range: Optional[Tuple[float, float]] = (0.8, 2.5)


def overlap_ratio(boxes: torch.Tensor) -> torch.Tensor:
    """Max over other boxes of intersection / own area. boxes [M, 4] (x1, y1, x2, y2) px -> [M]."""
    if boxes.shape[0] == 0:
        return boxes.new_zeros(0)
    x1 = torch.maximum(boxes[:, None, 0], boxes[None, :, 0])
    y1 = torch.maximum(boxes[:, None, 1], boxes[None, :, 1])
    x2 = torch.minimum(boxes[:, None, 2], boxes[None, :, 2])
    y2 = torch.minimum(boxes[:, None, 3], boxes[None, :, 3])
    inter = (x2 - x1).clamp(min=0) * (y2 - y1).clamp(min=0)
    area = ((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])).clamp(min=1e-9)
    inter.fill_diagonal_(0)
    return (inter / area[:, None]).max(dim=1).values


def select_boxes(boxes: torch.Tensor, scores: torch.Tensor, cfg: PseudoLabelConfig = PseudoLabelConfig()
                 ) -> torch.Tensor:
    """Boolean keep mask [M] for image boxes [M, 4] with scores [M] (the three filters of 5.3)."""
    w = boxes[:, 2] - boxes[:, 0]
    h = (boxes[:, 3] - boxes[:, 1]).clamp(min=1e-9)
    return (scores > cfg.score_thresh) & (w / h < cfg.max_aspect_ratio) & (overlap_ratio(boxes) < cfg.max_overlap)


def _in_boxes(uv: torch.Tensor, boxes: torch.Tensor, bottom_half: bool = False) -> torch.Tensor:
    """[M, N] membership of projected points uv [N, 2] in boxes [M, 4] (optionally bottom half only)."""
    top = (boxes[:, 1] + boxes[:, 3]) / 2 if bottom_half else boxes[:, 1]
    u, v = uv[None, :, 0], uv[None, :, 1]
    return (u >= boxes[:, None, 0]) & (u <= boxes[:, None, 2]) & (v >= top[:, None]) & (v <= boxes[:, None, 3])


def estimate_centers(points_xy: torch.Tensor, uv: torch.Tensor, boxes: torch.Tensor,
                     cfg: PseudoLabelConfig = PseudoLabelConfig()) -> Tuple[torch.Tensor, torch.Tensor]:
    """Person centres [M, 2] m (laser frame) and validity [M] for boxes [M, 4], points_xy [N, 2].

    A box is valid when its bottom half holds at least ``cfg.min_points`` points and the mean shift
    window never empties. Points with nan uv (behind the camera) belong to no box.
    """
    M = boxes.shape[0]
    if M == 0 or points_xy.shape[0] == 0:
        return points_xy.new_zeros(M, 2), torch.zeros(M, dtype=torch.bool, device=points_xy.device)
    member = _in_boxes(uv, boxes, bottom_half=True)                       # [M, N]
    rng = points_xy.norm(dim=1)[None].expand(M, -1)                        # [M, N]
    inf = torch.tensor(float("inf"), dtype=rng.dtype, device=rng.device)
    near_c = torch.where(member, rng, inf).min(dim=1).values               # 2-means init: extremes
    far_c = torch.where(member, rng, -inf).max(dim=1).values
    for _ in range(cfg.kmeans_iters):
        near = member & ((rng - near_c[:, None]).abs() <= (rng - far_c[:, None]).abs())
        far = member & ~near
        near_c = torch.where(near.any(1), (rng * near).sum(1) / near.sum(1).clamp(min=1), near_c)
        far_c = torch.where(far.any(1), (rng * far).sum(1) / far.sum(1).clamp(min=1), far_c)
    near = member & ((rng - near_c[:, None]).abs() <= (rng - far_c[:, None]).abs())
    nf = near.to(points_xy.dtype)
    center = (nf @ points_xy) / nf.sum(1, keepdim=True).clamp(min=1)      # [M, 2]
    valid = member.sum(1) >= max(cfg.min_points, 1)
    mf = member.to(points_xy.dtype)
    for _ in range(cfg.meanshift_iters):
        d = torch.cdist(center, points_xy)                                 # [M, N]
        w = mf * (d < cfg.meanshift_radius).to(points_xy.dtype)
        cnt = w.sum(1, keepdim=True)
        valid = valid & (cnt[:, 0] > 0)
        new = torch.where(cnt > 0, (w @ points_xy) / cnt.clamp(min=1), center)
        if torch.allclose(new, center, atol=1e-6):
            center = new
            break
        center = new
    return center, valid


def background_mask(uv: torch.Tensor, boxes: torch.Tensor, image_size: Tuple[int, int],
                    widen: float = 0.1) -> torch.Tensor:
    """Negatives [N]: points inside the image (W, H) that fall in no box, boxes widened by ``widen``."""
    W, H = image_size
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
    if boxes.shape[0] == 0:
        return inside
    half = (boxes[:, 2] - boxes[:, 0]) * (1 + widen) / 2
    cx = (boxes[:, 0] + boxes[:, 2]) / 2
    wide = torch.stack([cx - half, boxes[:, 1], cx + half, boxes[:, 3]], dim=1)
    return inside & ~_in_boxes(uv, wide).any(0)


def scan_to_xy(ranges: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Polar scan (ranges [P] m, angles [P] rad) -> points [P, 2] m in the laser frame."""
    return torch.stack([ranges * torch.cos(angles), ranges * torch.sin(angles)], dim=1)


@dataclass
class PseudoLabels:
    centers: torch.Tensor      # [K, 2] m, laser frame
    background: torch.Tensor   # bool [P], negative points
    kept_boxes: torch.Tensor   # bool [M], boxes that passed the filters and gave a centre


def generate_pseudo_labels(ranges: torch.Tensor, angles: torch.Tensor, boxes: torch.Tensor,
                           scores: torch.Tensor, K: torch.Tensor, T_cam_from_laser: torch.Tensor,
                           image_size: Tuple[int, int], laser_height: float = 0.0,
                           cfg: Optional[PseudoLabelConfig] = None) -> PseudoLabels:
    """Pseudo-labels for one scan seen by a pinhole camera. ``laser_height`` (m) lifts the scan plane
    when the extrinsics are given relative to the ground rather than to the laser. Non-finite ranges
    are no returns. Other cameras: :func:`pseudo_labels_with_camera`."""
    return pseudo_labels_with_camera(ranges, angles, boxes, scores, PinholeCamera(K, T_cam_from_laser, image_size),
                                     laser_height, cfg)


def pseudo_labels_with_camera(ranges: torch.Tensor, angles: torch.Tensor, boxes: torch.Tensor,
                              scores: torch.Tensor, camera, laser_height: float = 0.0,
                              cfg: Optional[PseudoLabelConfig] = None) -> PseudoLabels:
    """As :func:`generate_pseudo_labels` for any camera with ``project(xyz) -> (uv, depth)``,
    ``image_size`` (W, H) and ``focal_v`` (see :mod:`.cameras`)."""
    cfg = cfg or PseudoLabelConfig()
    boxes = torch.as_tensor(boxes, dtype=torch.float32).reshape(-1, 4)
    scores = torch.as_tensor(scores, dtype=torch.float32).reshape(-1)
    if boxes.shape[0] != scores.shape[0]:
        raise ValueError(f"pseudo-labels: {boxes.shape[0]} image boxes but {scores.shape[0]} scores")
    ranges = torch.as_tensor(ranges, dtype=torch.float32)
    angles = torch.as_tensor(angles, dtype=torch.float32)
    finite = torch.isfinite(ranges)
    xy = scan_to_xy(torch.where(finite, ranges, torch.zeros_like(ranges)), angles)
    xyz = torch.cat([xy, torch.full_like(xy[:, :1], laser_height)], dim=1)
    uv, _ = camera.project(xyz)
    uv = torch.where(finite[:, None], uv, torch.full_like(uv, float("nan")))
    keep = select_boxes(boxes, scores, cfg)
    centers, valid = estimate_centers(xy[finite], uv[finite], boxes[keep], cfg)
    if cfg.person_height_range is not None and centers.shape[0]:
        c3 = torch.cat([centers, torch.full_like(centers[:, :1], laser_height)], dim=1)
        _, depth = camera.project(c3)
        implied = depth * (boxes[keep, 3] - boxes[keep, 1]) / camera.focal_v
        lo, hi = cfg.person_height_range
        valid = valid & (implied >= lo) & (implied <= hi)
    kept = keep.clone()
    kept[keep] = valid
    return PseudoLabels(centers=centers[valid],
                        background=background_mask(uv, boxes, camera.image_size, cfg.background_widen),
                        kept_boxes=kept)


def pseudo_label_targets(points_xy: torch.Tensor, centers: torch.Tensor, background: torch.Tensor,
                         pos_radius: float = 0.4, reg_radius: float = 0.8, min_points: int = 5
                         ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-point training targets from pseudo-labels (thesis 5.4.1).

    Returns ``cls [P]`` (1 positive: < pos_radius of a kept centre; 0 background; -1 ignored),
    ``reg_mask [P]`` (< reg_radius of a kept centre) and ``reg_target [P, 2]`` (offset to that centre).
    Centres with fewer than ``min_points`` points within ``pos_radius`` are dropped first.
    """
    P = points_xy.shape[0]
    cls = torch.full((P,), -1, dtype=torch.long, device=points_xy.device)
    cls[background] = 0
    if centers.shape[0] == 0:
        return cls, torch.zeros(P, dtype=torch.bool, device=points_xy.device), points_xy.new_zeros(P, 2)
    d = torch.cdist(points_xy, centers)                                   # [P, K]
    enough = (d < pos_radius).sum(0) >= min_points
    d = torch.where(enough[None], d, torch.full_like(d, float("inf")))
    dmin, nearest = d.min(dim=1)
    cls[dmin < pos_radius] = 1
    reg_mask = dmin < reg_radius
    reg_target = centers[nearest] - points_xy
    return cls, reg_mask, reg_target


def label_rates(pred_cls: torch.Tensor, true_cls: torch.Tensor) -> Tuple[float, float]:
    """TPR and TNR of pseudo-label classification targets against ground-truth targets (table 5.2).

    Both are per-point targets in {1, 0, -1}; only points labelled (not -1) in both count.
    """
    both = (pred_cls >= 0) & (true_cls >= 0)
    pos = both & (true_cls == 1)
    neg = both & (true_cls == 0)
    tpr = float(((pred_cls == 1) & pos).sum()) / max(int(pos.sum()), 1)
    tnr = float(((pred_cls == 0) & neg).sum()) / max(int(neg.sum()), 1)
    return tpr, tnr
