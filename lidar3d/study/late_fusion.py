"""Late fusion of two person detectors' outputs in bird's-eye view (thesis chapter 6 recommends it).

Detections of detector A (e.g. DR-SPAAM on the 2D laser) and detector B (e.g. CenterPoint on the 3D
LiDAR) are matched one-to-one by BEV centre distance (Hungarian assignment, pairs farther than
``match_radius`` are not matched). A matched pair becomes one detection at the score-weighted mean
centre with a fused score; an unmatched detection keeps its position and its score times the
detector's ``unmatched_weight`` (the other sensor saw nothing there). A final distance (circle)
NMS removes duplicates inside each detector's own output. Boxes, when given, come from detector B where it took
part (3D boxes are better than boxes lifted from a 2D scan), otherwise from A.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
import torch

from ..ops.boxes import circle_nms


@dataclass
class Detections:
    """BEV person detections of one frame: centers [K, 2] m, scores [K], optional boxes [K, 7]."""
    centers: torch.Tensor
    scores: torch.Tensor
    boxes: Optional[torch.Tensor] = None

    def __post_init__(self):
        self.centers = torch.as_tensor(self.centers, dtype=torch.float32).reshape(-1, 2)
        self.scores = torch.as_tensor(self.scores, dtype=torch.float32).reshape(-1)
        if self.boxes is not None:
            self.boxes = torch.as_tensor(self.boxes, dtype=torch.float32).reshape(-1, 7)
        if self.centers.shape[0] != self.scores.shape[0]:
            raise ValueError(f"Detections: {self.centers.shape[0]} centres but {self.scores.shape[0]} scores")


def fuse_scores(sa: torch.Tensor, sb: torch.Tensor, mode: str) -> torch.Tensor:
    if mode == "max":
        return torch.maximum(sa, sb)
    if mode == "mean":
        return (sa + sb) / 2
    if mode == "noisy_or":
        return 1 - (1 - sa) * (1 - sb)
    raise ValueError(f"unknown score fusion '{mode}' (use 'max', 'mean' or 'noisy_or')")


class LateFusion:
    """Merge two detectors' BEV person detections; ``fusion(dets_a, dets_b) -> Detections``."""

    def __init__(self, match_radius: float = 0.5, score_fusion: str = "noisy_or",
                 unmatched_weight: Tuple[float, float] = (0.7, 0.7), nms_radius: float = 0.5):
        fuse_scores(torch.zeros(1), torch.zeros(1), score_fusion)  # validate the mode early
        self.match_radius = match_radius
        self.score_fusion = score_fusion
        self.unmatched_weight = unmatched_weight
        self.nms_radius = nms_radius

    def match(self, a: torch.Tensor, b: torch.Tensor) -> Tuple[np.ndarray, np.ndarray]:
        """One-to-one matches (rows of a, rows of b) with BEV distance < match_radius."""
        from scipy.optimize import linear_sum_assignment
        if a.shape[0] == 0 or b.shape[0] == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        d = torch.cdist(a, b).cpu().numpy()
        cost = np.where(d < self.match_radius, d, 1e6)
        ia, ib = linear_sum_assignment(cost)
        ok = d[ia, ib] < self.match_radius
        return ia[ok], ib[ok]

    def __call__(self, a: Detections, b: Detections) -> Detections:
        ia, ib = self.match(a.centers, b.centers)
        ia_t, ib_t = torch.as_tensor(ia, dtype=torch.long), torch.as_tensor(ib, dtype=torch.long)
        sa, sb = a.scores[ia_t], b.scores[ib_t]
        w = (sa / (sa + sb).clamp(min=1e-9))[:, None]
        matched_c = w * a.centers[ia_t] + (1 - w) * b.centers[ib_t]
        matched_s = fuse_scores(sa, sb, self.score_fusion)
        only_a = torch.ones(a.centers.shape[0], dtype=torch.bool)
        only_a[ia_t] = False
        only_b = torch.ones(b.centers.shape[0], dtype=torch.bool)
        only_b[ib_t] = False
        centers = torch.cat([matched_c, a.centers[only_a], b.centers[only_b]])
        scores = torch.cat([matched_s, a.scores[only_a] * self.unmatched_weight[0],
                            b.scores[only_b] * self.unmatched_weight[1]])
        boxes = None
        if a.boxes is not None and b.boxes is not None:
            mb = b.boxes[ib_t].clone()
            mb[:, :2] = matched_c
            boxes = torch.cat([mb, a.boxes[only_a], b.boxes[only_b]])
        keep = circle_nms(centers, scores, self.nms_radius)
        return Detections(centers[keep], scores[keep], None if boxes is None else boxes[keep])
