"""Equal-error-rate operating points and the detected-by-both / one / none table (thesis table 6.4)."""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np

from ..evaluation.ap_2d import match_frames, pr_curve


def eer_threshold(det_centers: List[np.ndarray], det_scores: List[np.ndarray], gt_centers: List[np.ndarray],
                  radius: float = 0.5) -> float:
    """Score threshold where precision equals recall (closest point of the PR curve), BEV centres in m."""
    scores, tp, num_gt = match_frames([np.asarray(c, np.float64).reshape(-1, 2) for c in det_centers],
                                      [np.asarray(s, np.float64).reshape(-1) for s in det_scores],
                                      [np.asarray(g, np.float64).reshape(-1, 2) for g in gt_centers], radius)
    if scores.size == 0:
        return float("inf")
    precision, recall, sorted_scores = pr_curve(scores, tp, num_gt)
    return float(sorted_scores[int(np.argmin(np.abs(precision - recall)))])


def detected_mask(det_centers: np.ndarray, det_scores: np.ndarray, gt_centers: np.ndarray, threshold: float,
                  radius: float = 0.5) -> np.ndarray:
    """bool ``[G]``: GT matched (greedy one-to-one by score, within ``radius``) by a detection >= threshold."""
    gt = np.asarray(gt_centers, np.float64).reshape(-1, 2)
    keep = np.asarray(det_scores).reshape(-1) >= threshold
    det = np.asarray(det_centers, np.float64).reshape(-1, 2)[keep]
    order = np.argsort(-np.asarray(det_scores).reshape(-1)[keep], kind="stable")
    hit = np.zeros(len(gt), dtype=bool)
    if len(det) == 0 or len(gt) == 0:
        return hit
    dist = np.linalg.norm(det[order][:, None] - gt[None], axis=2)
    for row in dist:   # greedy over the few detections of one frame
        d = np.where(hit, np.inf, row)
        j = int(np.argmin(d))
        if d[j] < radius:
            hit[j] = True
    return hit


def detected_by_table(hits: Dict[str, Sequence[np.ndarray]]) -> Dict[str, float]:
    """Fractions of GT detected by both, only A, only B, none: ``hits`` = {name_a: [bool G_f], name_b: ...}."""
    (na, ha), (nb, hb) = list(hits.items())
    a = np.concatenate([np.asarray(h, bool) for h in ha]) if len(ha) else np.zeros(0, bool)
    b = np.concatenate([np.asarray(h, bool) for h in hb]) if len(hb) else np.zeros(0, bool)
    n = max(len(a), 1)
    return {"both": float((a & b).sum()) / n, f"only {na}": float((a & ~b).sum()) / n,
            f"only {nb}": float((~a & b).sum()) / n, "none": float((~a & ~b).sum()) / n, "num_gt": float(len(a))}
