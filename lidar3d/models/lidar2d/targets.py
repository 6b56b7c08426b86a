"""Per-point training targets for 2D person detection, and the offset encoding they use.

A centre beam is positive when its point lies within ``pos_radius`` of a person centre, negative
when farther than ``neg_radius`` from every centre (points in between are ignored), and a no-return
beam is always negative. Offsets are expressed in the point's polar frame (along the ray, then
perpendicular, metres), so they do not depend on where the point sits around the sensor — just as
the cutouts do not.
"""
from __future__ import annotations

from typing import Dict, List, Optional

import torch

from .cutout import centre_points


def encode_offsets(centres: torch.Tensor, points: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Person centres ``[..., 2]`` relative to points ``[..., 2]`` in the polar frame of ``angles [...]``."""
    rel = centres - points
    cos, sin = torch.cos(angles), torch.sin(angles)
    return torch.stack([rel[..., 0] * cos + rel[..., 1] * sin, -rel[..., 0] * sin + rel[..., 1] * cos], dim=-1)


def decode_offsets(offsets: torch.Tensor, points: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`encode_offsets`: voted centres ``[..., 2]`` in the sensor frame."""
    cos, sin = torch.cos(angles), torch.sin(angles)
    return points + torch.stack([offsets[..., 0] * cos - offsets[..., 1] * sin,
                                 offsets[..., 0] * sin + offsets[..., 1] * cos], dim=-1)


def pad_centres(gt_centers: List, device, dtype=torch.float32) -> torch.Tensor:
    """List of ``[M_i, 2]`` centres -> ``[B, max M, 2]`` padded with +inf (never close to a point)."""
    tensors = [torch.as_tensor(g, dtype=dtype, device=device).reshape(-1, 2) for g in gt_centers]
    width = max([t.shape[0] for t in tensors] + [1])
    out = torch.full((len(tensors), width, 2), float("inf"), dtype=dtype, device=device)
    for i, t in enumerate(tensors):  # one copy per sample
        out[i, : t.shape[0]] = t
    return out


def assign_targets(ranges: torch.Tensor, angles: torch.Tensor, gt_centers: List, max_range: float,
                   pos_radius: float = 0.4, neg_radius: Optional[float] = None,
                   gt_boxes: Optional[List] = None) -> Dict[str, torch.Tensor]:
    """Targets for centre beams with ``ranges [B, N]`` at ``angles [B, N]`` (or ``[N]``).

    Returns ``cls [B, N]`` (1 person, 0 background, -1 ignore), ``offsets [B, N, 2]`` (to the
    nearest centre, polar frame) and ``gt_index [B, N]`` (index of that centre, -1 when none).
    ``gt_boxes`` (optional list of ``[M_i, 3]`` = width, length, yaw) adds ``boxes [B, N, 3]``.
    """
    neg_radius = pos_radius if neg_radius is None else neg_radius
    angles = angles.expand_as(ranges)
    points = centre_points(ranges, angles)                                  # [B, N, 2]
    centres = pad_centres(gt_centers, ranges.device, ranges.dtype)          # [B, G, 2]
    dist = torch.cdist(points, torch.nan_to_num(centres, posinf=1e6))       # [B, N, G]
    dist = dist.masked_fill(~torch.isfinite(centres[:, None, :, 0]), float("inf"))
    dmin, index = dist.min(-1) if dist.shape[-1] else (torch.full_like(ranges, float("inf")),
                                                        torch.zeros_like(ranges, dtype=torch.long))
    no_return = ranges >= max_range
    cls = torch.full_like(ranges, -1.0)
    cls = torch.where(dmin > neg_radius, torch.zeros_like(cls), cls)
    cls = torch.where(dmin < pos_radius, torch.ones_like(cls), cls)
    cls = torch.where(no_return, torch.zeros_like(cls), cls)
    nearest = torch.gather(torch.nan_to_num(centres, posinf=0.0), 1, index.unsqueeze(-1).expand(-1, -1, 2))
    out = dict(cls=cls, offsets=encode_offsets(nearest, points, angles),
               gt_index=torch.where(cls > 0, index, torch.full_like(index, -1)))
    if gt_boxes is not None:
        boxes = pad_centres([torch.as_tensor(b).reshape(-1, 3)[:, :2] for b in gt_boxes], ranges.device)
        yaw = pad_centres([torch.as_tensor(b).reshape(-1, 3)[:, 2:].repeat(1, 2) for b in gt_boxes], ranges.device)
        size = torch.gather(torch.nan_to_num(boxes, posinf=1.0), 1, index.unsqueeze(-1).expand(-1, -1, 2))
        yaw = torch.gather(torch.nan_to_num(yaw, posinf=0.0), 1, index.unsqueeze(-1).expand(-1, -1, 2))[..., 0]
        out["boxes"] = torch.stack([size[..., 0], size[..., 1], yaw], dim=-1)
    return out
