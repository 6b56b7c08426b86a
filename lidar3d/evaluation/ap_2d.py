"""DistanceAP: the DROW / DR-SPAAM metric for 2D person detection (thesis 4.4).

A detection is a true positive when an unmatched ground-truth centre lies within ``radius`` metres.
Within a frame, detections are matched greedily one-to-one in decreasing score order, each to the
nearest still-unmatched centre. Over all frames the detections are ranked by score to build the
precision-recall curve, from which we report, per radius d:

* ``AP_d``: area under the precision envelope (all-points interpolation, VOC 2010+);
* ``peak_F1_d``: the maximum harmonic mean of precision and recall along the curve;
* ``EER_d``: the equal-error rate, precision (= recall) where the curve crosses precision = recall.

``curves(results)`` returns the raw PR curves for plotting. Frames are matched simultaneously: the
loop runs over detection ranks (at most the largest per-frame count), vectorised across frames.
"""
from __future__ import annotations

from typing import Any, Dict, List, Sequence

import numpy as np

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import voc_ap


def _np(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def match_frames(det_centers: List[np.ndarray], det_scores: List[np.ndarray], gt_centers: List[np.ndarray],
                 radius: float):
    """Greedy one-to-one matching in every frame; returns all scores ``[D]`` and TP flags ``[D]``, #GT."""
    num_frames = len(det_centers)
    counts = np.array([len(s) for s in det_scores], dtype=np.int64)
    gt_counts = np.array([len(g) for g in gt_centers], dtype=np.int64)
    kmax, gmax = int(counts.max(initial=0)), int(gt_counts.max(initial=0))
    scores = np.full((num_frames, kmax), -np.inf)
    dets = np.zeros((num_frames, kmax, 2))
    gts = np.full((num_frames, max(gmax, 1), 2), np.inf)
    for f in range(num_frames):  # packing only; matching below is vectorised over frames
        order = np.argsort(-det_scores[f], kind="stable")
        scores[f, : counts[f]] = det_scores[f][order]
        dets[f, : counts[f]] = det_centers[f][order]
        gts[f, : gt_counts[f]] = gt_centers[f]
    tp = np.zeros((num_frames, kmax), dtype=bool)
    if kmax and gmax:
        dist = np.linalg.norm(dets[:, :, None, :] - gts[:, None, :, :], axis=-1)   # [F, K, G]
        dist = np.where(np.isfinite(dist), dist, np.inf)
        taken = np.zeros((num_frames, gmax), dtype=bool)
        rows = np.arange(num_frames)
        for k in range(kmax):  # rank k of every frame at once
            d = np.where(taken, np.inf, dist[:, k])
            j = np.argmin(d, axis=1)
            ok = (d[rows, j] < radius) & (k < counts)
            tp[ok, k] = True
            taken[rows[ok], j[ok]] = True
    valid = np.arange(kmax)[None, :] < counts[:, None]
    return scores[valid], tp[valid], int(gt_counts.sum())


def pr_curve(scores: np.ndarray, tp: np.ndarray, num_gt: int):
    """Precision and recall ``[D]`` at every score threshold (detections sorted by score)."""
    order = np.argsort(-scores, kind="stable")
    tp = tp[order]
    ctp = np.cumsum(tp)
    cfp = np.cumsum(~tp)
    precision = ctp / np.maximum(ctp + cfp, 1)
    recall = ctp / max(num_gt, 1)
    return precision, recall, scores[order]


def summarize(precision: np.ndarray, recall: np.ndarray) -> Dict[str, float]:
    """AP, peak-F1 and EER of one PR curve (0 for an empty curve)."""
    if precision.size == 0:
        return dict(ap=0.0, peak_f1=0.0, eer=0.0)
    f1 = 2 * precision * recall / np.maximum(precision + recall, 1e-12)
    # EER: where precision (falling) meets recall (rising) as the threshold drops; points where both
    # are 0 (leading false positives) do not count. No crossing: the closest approach.
    live = (precision + recall) > 0
    if not live.any():
        return dict(ap=0.0, peak_f1=0.0, eer=0.0)
    crossed = np.flatnonzero(live & (precision <= recall))
    i = int(crossed[0]) if crossed.size else int(np.flatnonzero(live)[np.argmin(np.abs(precision - recall)[live])])
    return dict(ap=voc_ap(recall, precision), peak_f1=float(f1.max()), eer=float(0.5 * (precision[i] + recall[i])))


@METRICS.register()
class DistanceAP(BaseMetric):
    """AP / peak-F1 / EER at association radii ``radii`` (metres); headline ``AP_0.5``.

    Predictions: per sample ``dict(centers [K, 2], scores [K])``; ground truth: batch ``gt_centers``
    (list of ``[M, 2]``). ``max_distance`` (optional) keeps only detections and ground truth within
    that range of the sensor. Values are fractions in [0, 1].
    """

    primary = "AP_0.5"

    def __init__(self, radii: Sequence[float] = (0.3, 0.5), max_distance: float = None):
        super().__init__()
        self.radii = tuple(float(r) for r in radii)
        self.max_distance = max_distance
        if 0.5 not in self.radii:
            self.primary = f"AP_{self.radii[-1]:g}"

    def process(self, predictions: List[Dict[str, Any]], batch: Dict[str, Any]) -> None:
        gts = batch["gt_centers"]
        if len(gts) != len(predictions):
            raise ValueError(f"DistanceAP: {len(predictions)} predictions for {len(gts)} samples")
        for pred, gt in zip(predictions, gts):
            if "centers" not in pred or "scores" not in pred:
                raise KeyError(f"DistanceAP needs prediction keys 'centers' and 'scores', got {sorted(pred)}")
            c, s, g = _np(pred["centers"]).reshape(-1, 2), _np(pred["scores"]).reshape(-1), _np(gt).reshape(-1, 2)
            if c.shape[0] != s.shape[0]:
                raise ValueError(f"DistanceAP: {c.shape[0]} centers but {s.shape[0]} scores")
            if self.max_distance is not None:
                keep = np.linalg.norm(c, axis=1) <= self.max_distance
                c, s = c[keep], s[keep]
                g = g[np.linalg.norm(g, axis=1) <= self.max_distance]
            self.results.append(dict(centers=c, scores=s, gt=g))

    def curves(self, results: List[Dict[str, np.ndarray]]) -> Dict[float, Dict[str, np.ndarray]]:
        """PR curve (``precision``, ``recall``, ``thresholds``) for each radius."""
        out = {}
        for r in self.radii:
            scores, tp, num_gt = match_frames([x["centers"] for x in results], [x["scores"] for x in results],
                                              [x["gt"] for x in results], r)
            p, rec, thr = pr_curve(scores, tp, num_gt)
            out[r] = dict(precision=p, recall=rec, thresholds=thr)
        return out

    def compute(self, results: List[Dict[str, np.ndarray]]) -> Dict[str, float]:
        metrics = {}
        for r, curve in self.curves(results).items():
            s = summarize(curve["precision"], curve["recall"])
            metrics[f"AP_{r:g}"] = s["ap"]
            metrics[f"peak_F1_{r:g}"] = s["peak_f1"]
            metrics[f"EER_{r:g}"] = s["eer"]
        return metrics


def plot_pr_curves(curves: Dict[str, Dict[float, Dict[str, np.ndarray]]], path: str) -> None:
    """Save PR curves ``{label: DistanceAP.curves(...)}`` as a PNG (solid 0.5 m, dashed 0.3 m)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5))
    for i, (label, per_radius) in enumerate(curves.items()):
        for r, c in per_radius.items():
            ax.plot(c["recall"], c["precision"], color=f"C{i}", linestyle="-" if r >= 0.5 else "--",
                    label=f"{label} ({r:g} m)")
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
