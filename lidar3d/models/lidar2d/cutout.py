"""Distance-robust cutouts of a 2D laser scan (thesis eq. 3.1-3.2 / 4.1-4.2), vectorised in torch.

For every centre beam n with range r_n the cutout is the angular window of half-width
``arctan(0.5 * width / r_n)`` (a window ``width`` metres wide at the point's range), resampled to
``num_points`` values, centred by subtracting r_n, clipped to ``±depth`` metres and divided by
``depth`` so that every value lies in [-1, 1]. Beams outside the field of view and beams without a
return (NaN, inf, <= 0 or beyond ``max_range``) read as ``max_range``: background, i.e. +1 after
clipping for any person-sized centre range.

Two resampling modes:

* ``'sample'``: the beam nearest to each of the M bin centres (plain sampling);
* ``'area'``: each bin is the mean of ``area_samples`` nearest-beam reads spread over the bin, taken
  after centring and clipping, i.e. a discrete approximation of area-based (box filter) resampling.

Everything runs on the device of ``scans``; cost is O(N * M * area_samples) gathers.
"""
from __future__ import annotations

import math
from typing import Optional

import torch


def sanitize_ranges(ranges: torch.Tensor, max_range: float) -> torch.Tensor:
    """Ranges with NaN / inf / non-positive / too far values replaced by ``max_range`` (no return)."""
    bad = ~torch.isfinite(ranges) | (ranges <= 0) | (ranges > max_range)
    return torch.where(bad, torch.full_like(ranges, max_range), ranges)


def angles_to_index(query: torch.Tensor, angles: torch.Tensor, circular: bool = False) -> torch.Tensor:
    """Index of the beam nearest to each query angle; -1 where the query is outside the scan's FoV.

    ``angles [P]`` radians, increasing (any spacing); ``query [...]`` radians. Returns int64 ``[...]``.
    A query more than half a beam spacing beyond the first/last beam is outside, unless the grid is
    ``circular`` (360 degrees), where queries wrap around.
    """
    num = angles.shape[0]
    step_first = (angles[1] - angles[0]) if num > 1 else angles.new_tensor(1.0)
    step_last = (angles[-1] - angles[-2]) if num > 1 else angles.new_tensor(1.0)
    if circular:
        start = angles[0] - 0.5 * step_first
        query = start + torch.remainder(query - start, 2 * math.pi)
    right = torch.searchsorted(angles.contiguous(), query.contiguous()).clamp_(1, max(num - 1, 1))
    left = right - 1
    pick_left = (query - angles[left]) < (angles[right] - query)
    index = torch.where(pick_left, left, right)
    outside = (query < angles[0] - 0.5 * step_first) | (query > angles[-1] + 0.5 * step_last)
    return torch.where(outside, torch.full_like(index, -1), index)


def is_full_circle(angles: torch.Tensor, tol: float = 1e-3) -> bool:
    """True when the angular grid covers 360 degrees (the first beam follows the last one)."""
    if angles.shape[0] < 2:
        return False
    step = float(angles[1] - angles[0])
    return abs(float(angles[-1] - angles[0]) + step - 2 * math.pi) < max(tol, 0.5 * abs(step))


def cutout_sample_angles(centre_angles: torch.Tensor, centre_ranges: torch.Tensor, width: float,
                         num_samples: int) -> torch.Tensor:
    """Angles ``[..., N, S]`` read by each cutout: S bin centres across ±arctan(0.5 width / r_n) (eq. 4.1).

    Bin s of S sits at ``a_n + Δa_n ((2 s + 1) / S - 1)``, so the window is split into S equal parts.
    """
    half = torch.atan(0.5 * width / centre_ranges)
    steps = (2 * torch.arange(num_samples, device=centre_angles.device, dtype=centre_angles.dtype) + 1) / num_samples - 1
    return centre_angles.unsqueeze(-1) + half.unsqueeze(-1) * steps


def make_cutouts(scans: torch.Tensor, angles: torch.Tensor, centre_index: Optional[torch.Tensor] = None,
                 centre_ranges: Optional[torch.Tensor] = None, width: float = 1.0, depth: float = 1.0,
                 num_points: int = 56, mode: str = "area", max_range: float = 29.96,
                 area_samples: int = 4) -> torch.Tensor:
    """Cutouts ``[..., N, M]`` in [-1, 1] from ``scans [..., P]`` (metres) on the grid ``angles [P]``.

    ``centre_index``: int64 ``[N]`` (shared) or ``[..., N]`` (per leading index) beams to centre on,
    default every beam. ``centre_ranges [..., N]``: the centre ranges r_n, default the scan's own range
    at ``centre_index``; pass the current scan's ranges to cut past scans at today's locations (DROW's
    fixed-location sampling for T > 1). ``width``/``depth`` metres, ``num_points`` = M.
    """
    if mode not in ("area", "sample"):
        raise ValueError(f"cutout mode must be 'area' or 'sample', got {mode!r}")
    if scans.shape[-1] != angles.shape[-1]:
        raise ValueError(f"scan has {scans.shape[-1]} ranges but the angular grid has {angles.shape[-1]} beams")
    angles = angles.to(device=scans.device, dtype=scans.dtype)
    lead = scans.shape[:-1]
    num_beams = scans.shape[-1]
    scans = sanitize_ranges(scans, max_range)
    if centre_index is None:
        centre_index = torch.arange(num_beams, device=scans.device)
    centre_index = centre_index.to(scans.device)
    if centre_index.dim() == 1:
        centre_index = centre_index.expand(*lead, centre_index.shape[0])
    centre_index = centre_index.expand(*lead, centre_index.shape[-1])
    if centre_ranges is None:
        centre_ranges = torch.gather(scans, -1, centre_index)
    else:
        centre_ranges = sanitize_ranges(centre_ranges.to(scans), max_range).expand(*lead, centre_index.shape[-1])
    centre_angles = angles[centre_index]                                    # [..., N]

    sub = area_samples if mode == "area" else 1
    query = cutout_sample_angles(centre_angles, centre_ranges, width, num_points * sub)   # [..., N, M S]
    index = angles_to_index(query, angles, circular=is_full_circle(angles))
    flat = scans.reshape(-1, num_beams)
    flat_index = index.reshape(flat.shape[0], -1)
    values = torch.gather(flat, 1, flat_index.clamp(min=0)).reshape(index.shape)
    values = torch.where(index < 0, torch.full_like(values, max_range), values)
    values = ((values - centre_ranges.unsqueeze(-1)).clamp(-depth, depth)) / depth
    if sub > 1:
        values = values.reshape(*values.shape[:-1], num_points, sub).mean(-1)
    return values


def centre_points(ranges: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Cartesian ``[..., N, 2]`` (x forward, y left, metres) of ranges ``[..., N]`` at ``angles [..., N]``."""
    return torch.stack([ranges * torch.cos(angles), ranges * torch.sin(angles)], dim=-1)


def subsample_index(num_beams: int, stride: int, device=None) -> torch.Tensor:
    """Centre beams for spatial subsampling: every ``stride``-th beam (thesis table 6.3)."""
    if stride < 1:
        raise ValueError(f"spatial subsampling stride must be >= 1, got {stride}")
    return torch.arange(0, num_beams, stride, device=device)
