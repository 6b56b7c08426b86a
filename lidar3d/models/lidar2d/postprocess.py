"""From per-point votes (voted centre + score) to detections: distance NMS or DROW's voting grid.

* ``distance_nms``: votes closer than ``radius`` are one person; keep the most confident (thesis 4.3.1).
  Greedy NMS computed exactly by a fixed-point iteration over the pairwise-distance matrix, so no
  Python loop over votes: a vote is kept iff no *kept* higher-scoring vote lies within ``radius``.
* ``vote_grid``: the original DROW aggregation. Votes are accumulated, weighted by score, into a BEV
  grid, blurred with a Gaussian, and local maxima above a threshold become detections, located at
  the score-weighted mean of the votes around the peak, scored ``1 - exp(-mass)``.

Both return ``centers [K, 2]``, ``scores [K]`` sorted by score, and ``assignment [N]``: the detection
each input vote supports (-1 for none), used by the tracklets.
"""
from __future__ import annotations

import math
from typing import Tuple

import torch
import torch.nn.functional as F


def distance_nms(centers: torch.Tensor, scores: torch.Tensor, radius: float = 0.5, score_thresh: float = 0.0,
                 max_candidates: int = 2048) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Greedy distance NMS of votes ``centers [N, 2]``, ``scores [N]`` -> (centers, scores, assignment)."""
    num = centers.shape[0]
    assignment = torch.full((num,), -1, dtype=torch.long, device=centers.device)
    candidates = torch.nonzero(scores > score_thresh).squeeze(1)
    if candidates.numel() == 0:
        return centers[:0], scores[:0], assignment
    order = candidates[torch.argsort(scores[candidates], descending=True)][:max_candidates]
    pts, sc = centers[order], scores[order]
    close = torch.cdist(pts, pts) < radius                                   # [K, K]
    k = pts.shape[0]
    higher = torch.ones(k, k, dtype=torch.bool, device=pts.device).triu(1)   # row j ranks above column i
    suppressor = close & higher                                              # j (row) can suppress i (col)
    keep = torch.ones(k, dtype=torch.bool, device=pts.device)
    for _ in range(k):  # converges in (length of the longest suppression chain) steps, usually < 5
        new_keep = ~(suppressor & keep[:, None]).any(0)
        if torch.equal(new_keep, keep):
            break
        keep = new_keep
    kept = torch.nonzero(keep).squeeze(1)
    # Each candidate supports the highest-ranked kept vote within radius (itself when kept).
    support = close[kept]                                                    # [K_kept, K]
    first = torch.where(support.any(0), support.float().argmax(0), torch.full((k,), -1, device=pts.device))
    assignment[order] = first
    return pts[kept], sc[kept], assignment


def vote_grid(centers: torch.Tensor, scores: torch.Tensor, bin_size: float = 0.1, blur_sigma: float = 0.1,
              score_thresh: float = 0.05, peak_thresh: float = 0.5, peak_window: int = 5,
              extent: float = None) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """DROW-style voting of ``centers [N, 2]``, ``scores [N]`` into a BEV grid -> (centers, scores, assignment).

    ``peak_thresh`` is on the blurred vote mass (sum of scores, Gaussian-weighted, peak weight 1).
    The grid spans the votes' bounding box (``extent`` metres from the sensor if given).
    """
    num = centers.shape[0]
    device = centers.device
    assignment = torch.full((num,), -1, dtype=torch.long, device=device)
    use = (scores > score_thresh) & torch.isfinite(centers).all(1)
    if extent is not None:
        use &= centers.abs().max(1).values < extent
    idx = torch.nonzero(use).squeeze(1)
    if idx.numel() == 0:
        return centers[:0], scores[:0], assignment
    pts, sc = centers[idx], scores[idx]
    radius_bins = max(1, int(math.ceil(3 * blur_sigma / bin_size)))
    margin = (radius_bins + peak_window) * bin_size
    origin = pts.min(0).values - margin
    cells = torch.floor((pts - origin) / bin_size).long()
    size = (cells.max(0).values + int(math.ceil(margin / bin_size)) + 1).tolist()
    flat = cells[:, 0] * size[1] + cells[:, 1]
    mass = torch.zeros(size[0] * size[1], device=device, dtype=sc.dtype).index_add_(0, flat, sc)
    grid = mass.view(1, 1, size[0], size[1])
    offs = torch.arange(-radius_bins, radius_bins + 1, device=device, dtype=sc.dtype) * bin_size
    kernel = torch.exp(-0.5 * (offs / max(blur_sigma, 1e-6)) ** 2)
    blurred = F.conv2d(grid, kernel.view(1, 1, -1, 1), padding=(radius_bins, 0))
    blurred = F.conv2d(blurred, kernel.view(1, 1, 1, -1), padding=(0, radius_bins))[0, 0]
    pooled = F.max_pool2d(blurred[None, None], peak_window, stride=1, padding=peak_window // 2)[0, 0]
    peaks = torch.nonzero((blurred >= pooled) & (blurred > peak_thresh))      # [K, 2]
    if peaks.numel() == 0:
        return centers[:0], scores[:0], assignment
    # Votes within the peak window of a peak support it; ties broken by nearest peak.
    d_cells = (cells[:, None, :] - peaks[None, :, :]).abs().max(-1).values   # [N', K]
    near = d_cells <= peak_window // 2
    dist = torch.where(near, (cells[:, None, :] - peaks[None, :, :]).float().norm(dim=-1),
                       torch.full(d_cells.shape, float("inf"), device=device))
    owner = torch.where(near.any(1), dist.argmin(1), torch.full((pts.shape[0],), -1, device=device))
    supported = owner >= 0
    k = peaks.shape[0]
    weight_sum = torch.zeros(k, device=device, dtype=sc.dtype).index_add_(0, owner[supported], sc[supported])
    pos_sum = torch.zeros(k, 2, device=device, dtype=sc.dtype).index_add_(
        0, owner[supported], sc[supported, None] * pts[supported])
    det_centers = pos_sum / weight_sum.clamp(min=1e-12)[:, None]
    det_scores = 1.0 - torch.exp(-blurred[peaks[:, 0], peaks[:, 1]])
    order = torch.argsort(det_scores, descending=True)
    rank = torch.empty_like(order)
    rank[order] = torch.arange(k, device=device)
    assignment[idx] = torch.where(supported, rank[owner.clamp(min=0)], owner)
    return det_centers[order], det_scores[order], assignment


def postprocess(centers: torch.Tensor, scores: torch.Tensor, cfg: dict):
    """Dispatch on ``cfg['type']`` ('nms' or 'vote'); other keys go to the chosen function."""
    cfg = dict(cfg)
    kind = cfg.pop("type", "nms")
    if kind == "nms":
        return distance_nms(centers, scores, **cfg)
    if kind == "vote":
        return vote_grid(centers, scores, **cfg)
    raise KeyError(f"unknown 2D post-processing type {kind!r}; use 'nms' or 'vote'")
