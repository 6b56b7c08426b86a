"""CenterPoint training targets: Gaussian heatmaps with the CenterNet radius, and regression targets.

All boxes of a batch are drawn at once: every box writes a ``(2 r_max + 1)^2`` patch of Gaussian values
into a flat heatmap with ``scatter_reduce(amax)``, so overlapping objects keep the larger value.
"""
from __future__ import annotations

from typing import List, Sequence, Tuple

import torch

from ...ops.boxes import encode_boxes_to_grid


def gaussian_radius(height: torch.Tensor, width: torch.Tensor, min_overlap: float = 0.5) -> torch.Tensor:
    """CenterNet/CenterPoint heatmap radius in cells for a box of ``height x width`` cells.

    The smallest root of CornerNet's three corner-shift cases (one corner in and one out, both in, both
    out). As in the CenterNet and CenterPoint code, the quadratic roots are halved with ``/ 2`` rather
    than ``/ (2 a)``, which makes the radius larger than the exact IoU bound; we keep that rule because
    the published models (and their gaussian_overlap / min_radius settings) were tuned with it.
    """
    hw, s = height * width, height + width
    # case 1: one corner inside, one outside the ground truth
    c1 = hw * (1 - min_overlap) / (1 + min_overlap)
    r1 = (s + torch.sqrt((s ** 2 - 4 * c1).clamp_min(0))) / 2
    # case 2: both corners inside
    c2 = (1 - min_overlap) * hw
    r2 = (2 * s + torch.sqrt((4 * s ** 2 - 16 * c2).clamp_min(0))) / 2
    # case 3: both corners outside
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * s
    c3 = (min_overlap - 1) * hw
    r3 = (b3 + torch.sqrt((b3 ** 2 - 4 * a3 * c3).clamp_min(0))) / 2
    return torch.minimum(torch.minimum(r1, r2), r3)


def draw_gaussian_heatmaps(centers: torch.Tensor, radii: torch.Tensor, channel: torch.Tensor,
                           batch: torch.Tensor, shape: Tuple[int, int, int, int]) -> torch.Tensor:
    """Heatmaps ``[B, K, H, W]`` with a Gaussian peak of value 1 at each integer ``centers [M, 2]`` (ix, iy).

    ``radii int64 [M]`` (cells; sigma = (2 r + 1) / 6 as in CenterNet), ``channel [M]`` the class channel and
    ``batch [M]`` the sample of each object. Objects outside the map must be filtered by the caller.
    """
    b, k, h, w = shape
    heat = torch.zeros(b * k * h * w, device=centers.device, dtype=torch.float32)
    if centers.shape[0] == 0:
        return heat.view(shape)
    r_max = int(radii.max())
    off = torch.arange(-r_max, r_max + 1, device=centers.device)
    oy, ox = torch.meshgrid(off, off, indexing="ij")
    ox, oy = ox.reshape(1, -1), oy.reshape(1, -1)  # [1, S]
    sigma = (2 * radii.float() + 1) / 6
    val = torch.exp(-(ox ** 2 + oy ** 2).float() / (2 * sigma[:, None] ** 2))  # [M, S]
    x = centers[:, :1] + ox
    y = centers[:, 1:2] + oy
    ok = (ox.abs() <= radii[:, None]) & (oy.abs() <= radii[:, None]) & (x >= 0) & (x < w) & (y >= 0) & (y < h)
    flat = ((batch[:, None] * k + channel[:, None]) * h + y) * w + x
    heat.scatter_reduce_(0, flat[ok], val[ok], reduce="amax")
    return heat.view(shape)


class CenterTargets:
    """Targets of one class group for a batch: heatmap, and flat positive locations with regression targets.

    ``heatmap [B, K, H, W]``; ``batch, iy, ix int64 [P]`` (P positives, one per object inside the map);
    ``targets [P, 8 + V]`` (offset x/y, z, log dx/dy/dz, sin, cos, extras such as velocity).
    """

    def __init__(self, heatmap, batch, iy, ix, targets):
        self.heatmap, self.batch, self.iy, self.ix, self.targets = heatmap, batch, iy, ix, targets


def build_center_targets(gt_boxes: Sequence[torch.Tensor], gt_labels: Sequence[torch.Tensor],
                         group: Sequence[int], map_hw: Tuple[int, int], grid_origin: Sequence[float],
                         cell_size: Sequence[float], num_extra: int, gaussian_overlap: float = 0.1,
                         min_radius: int = 2) -> CenterTargets:
    """Targets for class group ``group`` (global label ids; channel = position in the group).

    ``gt_boxes[b] [M_b, 7 + V']`` in metres (columns beyond ``7 + num_extra`` are dropped, missing extras
    are zero), ``gt_labels[b] [M_b]``. ``map_hw`` = (H, W) of the feature map; cell (ix, iy) covers
    x in ``origin_x + ix * cell_x`` ... (W along x, H along y).
    """
    h, w = map_hw
    device = gt_boxes[0].device if len(gt_boxes) else torch.device("cpu")
    group_t = torch.as_tensor(list(group), device=device, dtype=torch.long)
    boxes, labels, batch = [], [], []
    for b, (bx, lb) in enumerate(zip(gt_boxes, gt_labels)):  # loop over samples, not boxes
        bx = torch.as_tensor(bx, dtype=torch.float32, device=device).reshape(-1, bx.shape[-1] if bx.dim() else 7)
        lb = torch.as_tensor(lb, device=device).long().reshape(-1)
        if bx.shape[0] != lb.shape[0]:
            raise ValueError(f"sample {b}: {bx.shape[0]} gt_boxes but {lb.shape[0]} gt_labels")
        if bx.shape[0] and bx.shape[1] < 7:
            raise ValueError(f"sample {b}: gt_boxes need 7 columns (x, y, z, dx, dy, dz, yaw), got {bx.shape[1]}")
        extra = bx[:, 7:7 + num_extra]
        if extra.shape[1] < num_extra:
            extra = torch.cat([extra, extra.new_zeros(bx.shape[0], num_extra - extra.shape[1])], 1)
        boxes.append(torch.cat([bx[:, :7], extra], 1))
        labels.append(lb)
        batch.append(torch.full_like(lb, b))
    boxes = torch.cat(boxes) if boxes else torch.zeros(0, 7 + num_extra, device=device)
    labels = torch.cat(labels) if labels else torch.zeros(0, dtype=torch.long, device=device)
    batch = torch.cat(batch) if batch else torch.zeros(0, dtype=torch.long, device=device)
    in_group = (labels[:, None] == group_t[None, :])
    channel = in_group.float().argmax(1)
    keep = in_group.any(1)
    cells, targets = encode_boxes_to_grid(boxes, grid_origin, cell_size)
    keep &= (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
    keep &= (boxes[:, 3] > 0) & (boxes[:, 4] > 0) & (boxes[:, 5] > 0)
    boxes, cells, targets, channel, batch = boxes[keep], cells[keep], targets[keep], channel[keep], batch[keep]
    radius = gaussian_radius(boxes[:, 4] / cell_size[1], boxes[:, 3] / cell_size[0], gaussian_overlap)
    radius = radius.floor().long().clamp_min(min_radius)
    heat = draw_gaussian_heatmaps(cells, radius, channel, batch, (len(gt_boxes), len(group), h, w))
    return CenterTargets(heat, batch, cells[:, 1], cells[:, 0], targets)


def split_groups(class_names: Sequence[str], tasks) -> List[List[int]]:
    """Class groups as lists of label ids. ``tasks`` is None (one group of all classes) or a list of
    lists of class names; an unknown name raises an error naming it."""
    if tasks is None:
        return [list(range(len(class_names)))]
    groups = []
    for t in tasks:
        names = t["class_names"] if isinstance(t, dict) else t
        missing = [n for n in names if n not in class_names]
        if missing:
            raise KeyError(f"CenterHead tasks: unknown class name(s) {missing}; class_names are {list(class_names)}")
        groups.append([list(class_names).index(n) for n in names])
    return groups
