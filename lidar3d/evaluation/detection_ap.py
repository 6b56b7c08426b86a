"""Helpers shared by the 3D detection metrics: reading prediction dicts, VOC-style AP, greedy matching."""
from __future__ import annotations

from typing import Any, Dict, Sequence

import numpy as np

BOX_KEYS = ("boxes_3d", "boxes", "pred_boxes", "bboxes_3d")
SCORE_KEYS = ("scores_3d", "scores", "pred_scores")
LABEL_KEYS = ("labels_3d", "labels", "pred_labels")


def to_numpy(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def get_field(pred: Dict[str, Any], keys: Sequence[str], default=None, what: str = "field"):
    """The first of ``keys`` present in ``pred`` as numpy (``default`` when none is, else KeyError)."""
    for k in keys:
        if k in pred and pred[k] is not None:
            return to_numpy(pred[k])
    if default is not None:
        return default
    raise KeyError(f"prediction has no {what} (looked for {list(keys)}; has {list(pred)})")


def voc_ap(recall: np.ndarray, precision: np.ndarray) -> float:
    """Area under the precision envelope (VOC 2010+ "all points"), recall/precision in matching order."""
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[0.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    idx = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))


def greedy_match(quality: np.ndarray, threshold: float, gt_ignore: np.ndarray = None, voc: bool = False):
    """One frame's greedy one-to-one matching, detections taken by decreasing score (already sorted).

    ``quality [D, G]`` is higher-is-better (IoU, or minus a distance), a match needs ``> threshold``.
    Default: a detection takes the best *unmatched* counting GT, else the best unmatched ignored GT
    (``gt_ignore``), and is then neither TP nor FP. ``voc=True``: it looks at its best GT overall and
    is a false positive when that GT is already taken (PASCAL VOC / VoteNet rule).
    Returns ``tp [D] bool`` and ``ignored [D] bool``.
    """
    d, g = quality.shape
    tp = np.zeros(d, dtype=bool)
    ignored = np.zeros(d, dtype=bool)
    if g == 0:
        return tp, ignored
    gt_ignore = np.zeros(g, dtype=bool) if gt_ignore is None else np.asarray(gt_ignore, dtype=bool)
    taken = np.zeros(g, dtype=bool)
    for i in range(d):  # sequential by nature: each match removes a GT for the later detections
        if voc:
            j = int(np.argmax(quality[i]))
            if quality[i, j] > threshold and not taken[j]:
                taken[j] = True
                ignored[i], tp[i] = gt_ignore[j], not gt_ignore[j]
            continue
        for pool in (~gt_ignore, gt_ignore):
            q = np.where(taken | ~pool, -np.inf, quality[i])
            j = int(np.argmax(q))
            if q[j] > threshold:
                taken[j] = True
                ignored[i], tp[i] = gt_ignore[j], not gt_ignore[j]
                break
    return tp, ignored


def average_precision_from_matches(scores: np.ndarray, tp: np.ndarray, ignored: np.ndarray, num_gt: int):
    """AP (VOC all-point) + the PR curve from pooled detections; ties in score keep input order."""
    if num_gt == 0:
        return float("nan"), np.zeros(0), np.zeros(0)
    keep = ~ignored
    scores, tp = scores[keep], tp[keep]
    order = np.argsort(-scores, kind="stable")
    tp = tp[order].astype(np.float64)
    ctp = np.cumsum(tp)
    cfp = np.cumsum(1.0 - tp)
    recall = ctp / num_gt
    precision = ctp / np.maximum(ctp + cfp, np.finfo(np.float64).eps)
    return voc_ap(recall, precision), recall, precision
