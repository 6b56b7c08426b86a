"""DistanceAP: the DROW / DR-SPAAM metric for 2D person detection (thesis 4.4), by its reference definition.

The reference is the published evaluation of DROW v2 and DR-SPAAM (``prec_rec_2d`` and ``eval_prec_rec``
in the DR-SPAAM code, from DROW v2's ``utils``); ``ap_mode='reference'`` (the default) equals it:

* detections of all frames are ranked by score (ties: the later detection first, as its reversed
  merge sort does); accepting one detection re-solves its frame's matching as the *maximum* one-to-one
  assignment of the frame's accepted detections to ground-truth centres within ``radius`` metres
  (distance <= the radius, held in float32 as there);
* after each accepted detection, precision = TP / accepted and recall = TP / #GT over all frames;
* ``AP_d`` is the trapezoidal area under those raw (recall, precision) points (``sklearn.metrics.auc``;
  no point is added at recall 0, and a single point has no area);
* ``peak_F1_d`` is the largest harmonic mean of precision and recall on the curve;
* ``EER_d`` is taken after the first nonzero precision and recall: the point where they are closest,
  as their mean.

Adding a detection raises a frame's maximum matching by at most one, so instead of a full assignment
per detection each frame keeps its matching and tries one augmenting path from the new detection
(Kuhn's algorithm run incrementally), with ground-truth sets as bit masks.

``ap_mode='envelope'`` is the earlier variant: greedy matching in score order to the nearest unmatched
centre (distance < radius) and the area under the precision envelope (VOC 2010+); it reads higher
than the reference and is not comparable with published DROW / DR-SPAAM numbers. ``curves(results)``
returns the raw PR curves for plotting. Without ground truth every value is NaN (null in metric files).
"""
from __future__ import annotations

from typing import Any, Dict, List, Sequence

import numpy as np

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import voc_ap

AP_MODES = ("reference", "envelope")


def _np(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def _rank_order(scores: np.ndarray, mode: str = "reference") -> np.ndarray:
    """Indices by decreasing score. Ties: the later index first in the reference (its reversed stable
    ascending sort), the earlier one first in the envelope variant."""
    if mode == "envelope":
        return np.argsort(-scores, kind="stable")
    return np.argsort(scores, kind="stable")[::-1]


def _pack(det_centers, det_scores, gt_centers, mode):
    """Detections of every frame in rank order, padded to ``[F, K]``, and ground truth ``[F, G, 2]``."""
    num_frames = len(det_centers)
    counts = np.array([len(s) for s in det_scores], dtype=np.int64)
    gt_counts = np.array([len(g) for g in gt_centers], dtype=np.int64)
    kmax, gmax = int(counts.max(initial=0)), int(gt_counts.max(initial=0))
    scores = np.full((num_frames, kmax), -np.inf)
    dets = np.zeros((num_frames, kmax, 2))
    order = np.zeros((num_frames, kmax), dtype=np.int64)
    gts = np.full((num_frames, max(gmax, 1), 2), np.inf)
    for f in range(num_frames):  # packing only; the distances below are vectorised over frames
        o = _rank_order(np.asarray(det_scores[f]), mode)
        scores[f, : counts[f]] = det_scores[f][o]
        dets[f, : counts[f]] = det_centers[f][o]
        order[f, : counts[f]] = o
        gts[f, : gt_counts[f]] = gt_centers[f]
    dist = np.linalg.norm(dets[:, :, None, :] - gts[:, None, :gmax, :], axis=-1) if kmax and gmax else \
        np.full((num_frames, kmax, gmax), np.inf)
    return scores, order, counts, gt_counts, np.where(np.isfinite(dist), dist, np.inf)


def _augment(d: int, adj: List[int], owner: List[int], seen: List[int]) -> int:
    """One Kuhn step from detection ``d`` over GT bit masks ``adj``: flips an augmenting path into
    ``owner`` (GT -> detection) and returns the free GT it ended at, or -1. ``seen[0]``: visited GTs."""
    cand = adj[d] & ~seen[0]
    while cand:
        low = cand & -cand
        g = low.bit_length() - 1
        seen[0] |= low
        end = g if owner[g] < 0 else _augment(owner[g], adj, owner, seen)
        if end >= 0:
            owner[g] = d
            return end
        cand = adj[d] & ~seen[0]
    return -1


def max_matching_gains(within: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``within [F, K, G]`` (detection k of frame f may match GT g, detections in rank order) ->
    ``gain [F, K]``: 1 where accepting detection k raises the frame's maximum matching."""
    num_frames, kmax, gmax = within.shape
    gain = np.zeros((num_frames, kmax), dtype=bool)
    if not kmax or not gmax:
        return gain
    if gmax <= 62:
        masks = (within.astype(np.int64) << np.arange(gmax, dtype=np.int64)).sum(-1).tolist()
    else:
        masks = [[sum(1 << int(g) for g in np.flatnonzero(row)) for row in frame] for frame in within]
    for f in range(num_frames):  # sequential by nature within a frame; frames are independent
        adj, k = masks[f], int(counts[f])
        if not any(adj[:k]):
            continue
        owner, free = [-1] * gmax, (1 << gmax) - 1
        for d in range(k):
            m = adj[d]
            if not m:
                continue
            hit = m & free
            if hit:  # a free GT in reach: the common case, no search
                low = hit & -hit
                owner[low.bit_length() - 1] = d
                free ^= low
                gain[f, d] = True
            else:
                end = _augment(d, adj, owner, [0])
                if end >= 0:
                    free ^= 1 << end
                    gain[f, d] = True
    return gain


def match_frames(det_centers: List[np.ndarray], det_scores: List[np.ndarray], gt_centers: List[np.ndarray],
                 radius: float, mode: str = "reference"):
    """Per detection: its score ``[D]`` and whether it is a true positive ``[D]``, and #GT.

    ``reference``: a detection is "TP" when accepting it (in rank order) raised its frame's maximum
    matching, so the running sum in rank order is the reference's TP count. ``envelope``: greedy
    one-to-one matching in score order, each detection to the nearest unmatched centre.
    """
    if mode not in AP_MODES:
        raise ValueError(f"DistanceAP: ap_mode must be one of {AP_MODES}, got {mode!r}")
    scores, order, counts, gt_counts, dist = _pack(det_centers, det_scores, gt_centers, mode)
    num_frames, kmax = scores.shape
    if mode == "reference":
        tp = max_matching_gains(dist <= float(np.float32(radius)), counts)
    else:
        tp = np.zeros((num_frames, kmax), dtype=bool)
        if kmax and dist.shape[2]:
            taken = np.zeros((num_frames, dist.shape[2]), dtype=bool)
            rows = np.arange(num_frames)
            for k in range(kmax):  # rank k of every frame at once
                d = np.where(taken, np.inf, dist[:, k])
                j = np.argmin(d, axis=1)
                ok = (d[rows, j] < radius) & (k < counts)
                tp[ok, k] = True
                taken[rows[ok], j[ok]] = True
    valid = np.arange(kmax)[None, :] < counts[:, None]
    # back to the caller's order: frame by frame, detections as given
    index = np.zeros((num_frames, kmax), dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    index[:] = offsets[:, None] + order
    out_scores, out_tp = np.zeros(int(counts.sum())), np.zeros(int(counts.sum()), dtype=bool)
    out_scores[index[valid]] = scores[valid]
    out_tp[index[valid]] = tp[valid]
    return out_scores, out_tp, int(gt_counts.sum())


def pr_curve(scores: np.ndarray, tp: np.ndarray, num_gt: int, mode: str = "reference"):
    """Precision and recall ``[D]`` after each detection in rank order (see ``_rank_order``), and the
    scores in that order. Recall is NaN without ground truth."""
    order = _rank_order(np.asarray(scores), mode)
    ctp = np.cumsum(tp[order])
    precision = ctp / np.arange(1, len(order) + 1)
    recall = ctp / num_gt if num_gt else np.full(len(order), np.nan)
    return precision, recall, np.asarray(scores)[order]


def summarize(precision: np.ndarray, recall: np.ndarray, mode: str = "reference", num_gt: int = None
              ) -> Dict[str, float]:
    """AP, peak-F1 and EER of one PR curve: NaN without ground truth (``num_gt == 0``, or a NaN
    recall), 0 for a curve with no detection or no true positive."""
    if num_gt == 0 or (precision.size and np.isnan(recall).all()):
        return dict(ap=float("nan"), peak_f1=float("nan"), eer=float("nan"))
    if precision.size == 0 or not (recall > 0).any():
        return dict(ap=0.0, peak_f1=0.0, eer=0.0)
    if mode == "envelope":
        f1 = 2 * precision * recall / np.maximum(precision + recall, 1e-12)
        # where precision (falling) meets recall (rising); leading false positives do not count
        live = (precision + recall) > 0
        crossed = np.flatnonzero(live & (precision <= recall))
        i = int(crossed[0]) if crossed.size else \
            int(np.flatnonzero(live)[np.argmin(np.abs(precision - recall)[live])])
        return dict(ap=voc_ap(recall, precision), peak_f1=float(f1.max()),
                    eer=float(0.5 * (precision[i] + recall[i])))
    f1 = 2 * precision * recall / np.clip(precision + recall, 1e-16, 2 + 1e-16)
    ap = float(np.sum(np.diff(recall) * (precision[1:] + precision[:-1]) / 2.0))
    p1, r1 = int(np.flatnonzero(precision != 0)[0]), int(np.flatnonzero(recall != 0)[0])
    n = min(len(precision) - p1, len(recall) - r1)
    i = int(np.argmin(np.abs(precision[p1:p1 + n] - recall[r1:r1 + n])))
    return dict(ap=ap, peak_f1=float(f1.max()), eer=float((precision[p1 + i] + recall[r1 + i]) / 2))


@METRICS.register()
class DistanceAP(BaseMetric):
    """AP / peak-F1 / EER at association radii ``radii`` (metres); headline ``AP_0.5``.

    Predictions: per sample ``dict(centers [K, 2], scores [K])``; ground truth: batch ``gt_centers``
    (list of ``[M, 2]``). ``max_distance`` (optional) keeps only detections and ground truth within
    that range of the sensor. ``ap_mode``: ``'reference'`` (the published DROW / DR-SPAAM evaluation,
    default) or ``'envelope'`` (see the module docstring). Values are fractions in [0, 1].
    """

    primary = "AP_0.5"

    def __init__(self, radii: Sequence[float] = (0.3, 0.5), max_distance: float = None, ap_mode: str = "reference"):
        super().__init__()
        if ap_mode not in AP_MODES:
            raise ValueError(f"DistanceAP: ap_mode must be one of {AP_MODES}, got {ap_mode!r}")
        self.radii = tuple(float(r) for r in radii)
        self.max_distance = max_distance
        self.ap_mode = ap_mode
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
        """PR curve (``precision``, ``recall``, ``thresholds``) and ``num_gt`` for each radius."""
        out = {}
        for r in self.radii:
            scores, tp, num_gt = match_frames([x["centers"] for x in results], [x["scores"] for x in results],
                                              [x["gt"] for x in results], r, self.ap_mode)
            p, rec, thr = pr_curve(scores, tp, num_gt, self.ap_mode)
            out[r] = dict(precision=p, recall=rec, thresholds=thr, num_gt=num_gt)
        return out

    def compute(self, results: List[Dict[str, np.ndarray]]) -> Dict[str, float]:
        metrics = {}
        for r, curve in self.curves(results).items():
            s = summarize(curve["precision"], curve["recall"], self.ap_mode, curve["num_gt"])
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
