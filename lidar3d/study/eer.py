"""Equal-error-rate operating points and the detected-by-both / one / none table (thesis table 6.4)."""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence

import numpy as np

from ..evaluation.detection_ap import greedy_match


def _frame_matches(centers, scores, gt, counted, radius: float):
    """Score-sorted greedy matching of one frame: (sorted scores, tp [D], ignored [D], hit [G])."""
    det = np.asarray(centers, np.float64).reshape(-1, 2)
    sc = np.asarray(scores, np.float64).reshape(-1)
    gt = np.asarray(gt, np.float64).reshape(-1, 2)
    order = np.argsort(-sc, kind="stable")
    quality = -np.linalg.norm(det[order][:, None] - gt[None], axis=2) if len(det) and len(gt) \
        else np.zeros((len(det), len(gt)))
    tp, ign = greedy_match(quality, -radius, gt_ignore=~np.asarray(counted, bool))
    return sc[order], tp, ign


def eer_threshold(det_centers: List[np.ndarray], det_scores: List[np.ndarray], gt_centers: List[np.ndarray],
                  radius: float = 0.5, gt_counted: Optional[List[np.ndarray]] = None) -> float:
    """Score threshold where precision equals recall (closest point of the PR curve), BEV centres in m.

    ``gt_counted`` (bool per GT) marks the GT of the evaluation setting; a detection matched to another
    GT is neither a true nor a false positive (as in :mod:`lidar3d.evaluation.jrdb_metric`).
    """
    counted = gt_counted or [np.ones(len(np.asarray(g).reshape(-1, 2)), bool) for g in gt_centers]
    all_s, all_tp = [], []
    num_gt = 0
    for c, s, g, k in zip(det_centers, det_scores, gt_centers, counted):
        sc, tp, ign = _frame_matches(c, s, g, k, radius)
        all_s.append(sc[~ign])
        all_tp.append(tp[~ign])
        num_gt += int(np.asarray(k, bool).sum())
    scores = np.concatenate(all_s) if all_s else np.zeros(0)
    if scores.size == 0 or num_gt == 0:
        return float("inf")
    order = np.argsort(-scores, kind="stable")
    tp = np.concatenate(all_tp)[order]
    ctp = np.cumsum(tp)
    precision = ctp / np.arange(1, len(tp) + 1)
    recall = ctp / num_gt
    return float(scores[order][int(np.argmin(np.abs(precision - recall)))])


def detected_mask(det_centers: np.ndarray, det_scores: np.ndarray, gt_centers: np.ndarray, threshold: float,
                  radius: float = 0.5) -> np.ndarray:
    """bool ``[G]``: GT matched (greedy one-to-one by score, within ``radius``) by a detection >= threshold."""
    gt = np.asarray(gt_centers, np.float64).reshape(-1, 2)
    keep = np.asarray(det_scores).reshape(-1) >= threshold
    det = np.asarray(det_centers, np.float64).reshape(-1, 2)[keep]
    sc = np.asarray(det_scores, np.float64).reshape(-1)[keep]
    order = np.argsort(-sc, kind="stable")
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
