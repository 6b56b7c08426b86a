"""Jump-distance cluster baseline for 2D laser person detection (no learning).

The classic hand-made pipeline that learned detectors (DROW, DR-SPAAM) are compared with: cut the scan
where consecutive points are farther apart than ``jump_dist``, keep segments whose extent is leg-sized,
and pair nearby legs into persons. It serves as the quality bar of the synthetic world: if this reaches
a trained DROW's AP, the world is too easy.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import numpy as np
import torch
from torch import nn

from ...registry import MODELS


def leg_segments(scan: np.ndarray, angles: np.ndarray, jump_dist: float = 0.15, min_width: float = 0.03,
                 max_width: float = 0.25, min_points: int = 2, max_range: float = 20.0,
                 no_return_value: Optional[float] = 29.96, leg_radius: float = 0.06
                 ) -> Tuple[np.ndarray, np.ndarray]:
    """Leg candidates of one scan [P]: centres [L, 2] (sensor frame, metres) and widths [L].

    A segment is a run of valid beams with consecutive points closer than ``jump_dist``. Its centre is
    the mean point pushed ``leg_radius`` away from the sensor (the laser sees the near half of a leg).
    """
    scan = np.asarray(scan, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    valid = np.isfinite(scan) & (scan < max_range)
    if no_return_value is not None:
        valid &= ~np.isclose(scan, no_return_value)
    idx = np.nonzero(valid)[0]
    if len(idx) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    r, a = scan[idx], angles[idx]
    pts = np.stack([r * np.cos(a), r * np.sin(a)], -1)
    gap = np.linalg.norm(np.diff(pts, axis=0), axis=1) > jump_dist
    gap |= np.diff(idx) > 1                       # a no-return beam also ends a segment
    seg = np.r_[0, np.cumsum(gap)]                # segment id per valid point
    n_seg = seg[-1] + 1
    count = np.bincount(seg, minlength=n_seg)
    first = np.r_[0, np.nonzero(gap)[0] + 1]
    last = np.r_[np.nonzero(gap)[0], len(pts) - 1]
    width = np.linalg.norm(pts[last] - pts[first], axis=1)
    mean = np.stack([np.bincount(seg, pts[:, k], n_seg) for k in range(2)], -1) / count[:, None]
    keep = (width >= min_width) & (width <= max_width) & (count >= min_points)
    centre = mean[keep]
    centre = centre + leg_radius * centre / (np.linalg.norm(centre, axis=1, keepdims=True) + 1e-9)
    return centre, width[keep]


def pair_legs(legs: np.ndarray, widths: np.ndarray, max_pair_dist: float = 0.55, single_score: float = 0.4,
              expected_width: float = 0.12, nms_dist: float = 0.3) -> Tuple[np.ndarray, np.ndarray]:
    """Persons from leg candidates: mutual nearest legs within ``max_pair_dist`` become one person at
    their midpoint; an unpaired leg is a person of lower score (its partner may be occluded).

    Returns centres [K, 2] and scores [K] in (0, 1], sorted by descending score.
    """
    n = len(legs)
    if n == 0:
        return np.zeros((0, 2), np.float32), np.zeros(0, np.float32)
    leg_score = np.exp(-((widths - expected_width) / 0.08) ** 2)
    d = np.linalg.norm(legs[:, None] - legs[None], axis=-1) + np.diag(np.full(n, np.inf))
    nn_idx = d.argmin(1)
    mutual = (nn_idx[nn_idx] == np.arange(n)) & (d[np.arange(n), nn_idx] <= max_pair_dist)
    lead = mutual & (np.arange(n) < nn_idx)
    i, j = np.nonzero(lead)[0], nn_idx[lead]
    pair_c = 0.5 * (legs[i] + legs[j])
    pair_s = 0.5 * (leg_score[i] + leg_score[j]) * (1.0 - 0.3 * d[i, j] / max_pair_dist)
    single = ~mutual
    centers = np.concatenate([pair_c, legs[single]])
    scores = np.concatenate([pair_s, single_score * leg_score[single]])
    order = np.argsort(-scores, kind="stable")
    centers, scores = centers[order], scores[order]
    # Suppress a lower-scored person within nms_dist of a higher-scored one.
    dd = np.linalg.norm(centers[:, None] - centers[None], axis=-1)
    earlier_close = np.triu(dd < nms_dist, k=1).any(0)
    keep = ~earlier_close
    return centers[keep].astype(np.float32), scores[keep].astype(np.float32)


@MODELS.register()
class JumpDistanceDetector(nn.Module):
    """Jump-distance leg detector wrapped in the model contract (``predict(batch)``; nothing to train).

    Reads the newest scan of ``batch['scans'] [B, T, P]`` with ``batch['scan_angles'] [B, P]`` and
    returns per sample ``dict(centers [K, 2], scores [K])`` in the sensor frame (metres).
    """

    def __init__(self, jump_dist: float = 0.15, min_width: float = 0.03, max_width: float = 0.25,
                 min_points: int = 2, max_range: float = 20.0, max_pair_dist: float = 0.55,
                 single_score: float = 0.4, no_return_value: Optional[float] = None):
        super().__init__()
        self.seg_args = dict(jump_dist=jump_dist, min_width=min_width, max_width=max_width,
                             min_points=min_points, max_range=max_range)
        self.pair_args = dict(max_pair_dist=max_pair_dist, single_score=single_score)
        self.no_return_value = no_return_value

    def detect(self, scan: np.ndarray, angles: np.ndarray, no_return_value: Optional[float] = None):
        """``(centers [K, 2], scores [K])`` for one scan [P] on the grid ``angles`` [P]."""
        nr = self.no_return_value if self.no_return_value is not None else no_return_value
        legs, widths = leg_segments(scan, angles, no_return_value=nr, **self.seg_args)
        return pair_legs(legs, widths, **self.pair_args)

    def predict(self, batch: Dict) -> List[Dict[str, np.ndarray]]:
        scans = torch.as_tensor(batch["scans"]).detach().cpu().numpy()
        angles = torch.as_tensor(batch["scan_angles"]).detach().cpu().numpy()
        if angles.ndim == 1:
            angles = np.broadcast_to(angles, (scans.shape[0], angles.shape[0]))
        metas = batch.get("meta") or [{}] * scans.shape[0]
        out = []
        for b in range(scans.shape[0]):  # one scan per sample; the per-scan work is vectorised
            c, s = self.detect(scans[b, -1], angles[b], metas[b].get("no_return_value", 29.96))
            out.append(dict(centers=c, scores=s))
        return out

    def loss(self, batch: Dict) -> Dict[str, torch.Tensor]:
        raise RuntimeError("JumpDistanceDetector has no trainable parameters; evaluate it with tools/test.py "
                           "or call predict(batch)")

    def forward(self, batch: Dict, mode: str = "predict"):
        return self.predict(batch) if mode == "predict" else self.loss(batch)
