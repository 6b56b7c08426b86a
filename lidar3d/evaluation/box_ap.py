"""BoxAP: per-class average precision of 3D box detections at IoU thresholds (BEV, 3D or axis-aligned).

A generic detection metric for worlds without an official evaluator (the synthetic 3D scenes and rooms),
following the PASCAL VOC 2010+ devkit: per sample, each detection, in order of decreasing score, is a
true positive when its highest-IoU ground truth of the same class has IoU >= threshold (``strict``:
> threshold, the rule of VoteNet's and 3DETR's ScanNet evaluation) and no higher-scoring detection took
that ground truth; otherwise it is a false positive, even when another ground truth above the threshold
is still free. AP is the area under the monotone precision envelope (all-point interpolation). A class
without ground truth in the whole set is left out of the mean; one with ground truth but no detection
counts 0.
"""
from __future__ import annotations

from typing import Any, Dict, List, Sequence

import numpy as np
import torch

from ..ops.boxes import axis_aligned_iou_3d, box_iou_3d, box_iou_bev
from ..registry import METRICS
from .base import BaseMetric

_IOU = {"bev": box_iou_bev, "3d": box_iou_3d, "axis_aligned": axis_aligned_iou_3d}


def _np(x, dtype) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=dtype)


def average_precision(tp: np.ndarray, scores: np.ndarray, num_gt: int) -> float:
    """All-point interpolated AP from per-detection true-positive flags and scores (any order)."""
    if num_gt == 0:
        return float("nan")
    if tp.size == 0:
        return 0.0
    order = np.argsort(-scores, kind="stable")
    tp = tp[order].astype(np.float64)
    ctp = np.cumsum(tp)
    recall = ctp / num_gt
    precision = ctp / np.arange(1, tp.size + 1)
    # monotone envelope, then sum precision over recall steps
    envelope = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.diff(np.concatenate([[0.0], recall]))
    return float((steps * envelope).sum())


def match_detections(iou: np.ndarray, scores: np.ndarray, threshold: float, strict: bool = False) -> np.ndarray:
    """True-positive flags ``[D]`` for one sample and class from ``iou [D, G]`` (VOC rule, vectorised);
    a match needs IoU >= ``threshold`` (> with ``strict``)."""
    d, g = iou.shape
    tp = np.zeros(d, dtype=bool)
    if d == 0 or g == 0:
        return tp
    order = np.argsort(-scores, kind="stable")
    best = iou.argmax(1)[order]
    best_iou = iou.max(1)[order]
    ok = best_iou > threshold if strict else best_iou >= threshold
    cand = np.nonzero(ok)[0]
    _, first = np.unique(best[cand], return_index=True)  # first (highest-score) claimant of each GT
    tp[order[cand[first]]] = True
    return tp


@METRICS.register()
class BoxAP(BaseMetric):
    """Mean AP over classes at each IoU threshold. Keys ``mAP_<iou_type>@<thr>`` and ``AP_<class>@<thr>``.

    Predictions per sample: ``boxes_3d [K, 7+]``, ``scores_3d [K]``, ``labels_3d [K]``; the batch gives
    ``gt_boxes`` and ``gt_labels`` lists. ``primary`` is the mAP at the first threshold.

    ``min_gt_points > 0`` ignores ground truth with fewer LiDAR points (``meta['num_lidar_points']``
    per box, as the synthetic worlds give it), as VOC ignores its "difficult" boxes: it does not count
    towards recall, and a detection whose best match is an ignored box is neither a true nor a false
    positive. It tells how much of a class's AP is lost on boxes a sensor barely sees.
    """

    def __init__(self, class_names: Sequence[str], iou_thresholds: Sequence[float] = (0.25, 0.5),
                 iou_type: str = "bev", strict: bool = False, min_gt_points: int = 0):
        super().__init__()
        if iou_type not in _IOU:
            raise KeyError(f"BoxAP: iou_type must be one of {sorted(_IOU)}, got {iou_type!r}")
        if not len(iou_thresholds):
            raise ValueError("BoxAP: iou_thresholds is empty")
        self.class_names = list(class_names)
        self.iou_thresholds = [float(t) for t in iou_thresholds]
        self.iou_type = iou_type
        self.strict = bool(strict)
        self.min_gt_points = int(min_gt_points)
        self.primary = f"mAP_{iou_type}@{self.iou_thresholds[0]:g}"

    def process(self, predictions: List[Dict[str, Any]], batch: Dict[str, Any]) -> None:
        if len(predictions) != len(batch["gt_boxes"]):
            raise ValueError(f"BoxAP: {len(predictions)} predictions for {len(batch['gt_boxes'])} samples")
        metas = batch.get("meta") or [{}] * len(predictions)
        for pred, gtb, gtl, meta in zip(predictions, batch["gt_boxes"], batch["gt_labels"], metas):
            for key in ("boxes_3d", "scores_3d", "labels_3d"):
                if key not in pred:
                    raise KeyError(f"BoxAP: prediction has no '{key}' (keys: {sorted(pred)})")
            n_gt = len(_np(gtl, np.int64).reshape(-1))
            ignore = np.zeros(n_gt, dtype=bool)
            if self.min_gt_points > 0:
                if "num_lidar_points" not in meta:
                    raise KeyError("BoxAP: min_gt_points needs meta['num_lidar_points'] (points per GT box); "
                                   f"the sample's meta has {sorted(meta)}")
                ignore = _np(meta["num_lidar_points"], np.int64).reshape(-1) < self.min_gt_points
                if len(ignore) != n_gt:
                    raise ValueError(f"BoxAP: meta['num_lidar_points'] has {len(ignore)} entries for {n_gt} GT boxes")
            self.results.append(dict(gt_ignore=ignore,
                boxes=_np(pred["boxes_3d"], np.float32).reshape(-1, max(7, np.shape(pred["boxes_3d"])[-1])),
                scores=_np(pred["scores_3d"], np.float32).reshape(-1),
                labels=_np(pred["labels_3d"], np.int64).reshape(-1),
                gt_boxes=_np(gtb, np.float32).reshape(-1, max(7, np.shape(gtb)[-1] if np.ndim(gtb) == 2 else 7)),
                gt_labels=_np(gtl, np.int64).reshape(-1)))

    def compute(self, results: List[Dict[str, np.ndarray]]) -> Dict[str, float]:
        iou_fn = _IOU[self.iou_type]
        tps = {(c, t): [] for c in range(len(self.class_names)) for t in self.iou_thresholds}
        scores = {(c, t): [] for c in range(len(self.class_names)) for t in self.iou_thresholds}
        num_gt = np.zeros(len(self.class_names), dtype=np.int64)
        for r in results:  # loop over samples; matching inside is vectorised
            ignore_all = r.get("gt_ignore", np.zeros(len(r["gt_labels"]), dtype=bool))
            for c in range(len(self.class_names)):
                dm, gm = r["labels"] == c, r["gt_labels"] == c
                ignored = ignore_all[gm]
                num_gt[c] += int((~ignored).sum())
                if not dm.any():
                    continue
                det, gt = torch.from_numpy(r["boxes"][dm][:, :7]), torch.from_numpy(r["gt_boxes"][gm][:, :7])
                iou = iou_fn(det.double(), gt.double()).numpy()
                sc = r["scores"][dm]
                keep = np.ones(len(sc), dtype=bool)
                any_ignored = bool(ignored.any())   # detections whose best match is an ignored box drop out
                if any_ignored:
                    best_iou, best_ignored = iou.max(1), ignored[iou.argmax(1)]
                for t in self.iou_thresholds:
                    tp = match_detections(iou, sc, t, self.strict)
                    if any_ignored:
                        hit = best_iou > t if self.strict else best_iou >= t
                        keep = ~(hit & best_ignored)
                    tps[(c, t)].append(tp[keep])
                    scores[(c, t)].append(sc[keep])
        out: Dict[str, float] = {}
        for t in self.iou_thresholds:
            aps = []
            for c, name in enumerate(self.class_names):
                sc = np.concatenate(scores[(c, t)]) if scores[(c, t)] else np.zeros(0)
                tp = np.concatenate(tps[(c, t)]) if tps[(c, t)] else np.zeros(0, dtype=bool)
                ap = average_precision(tp, sc, int(num_gt[c]))
                if not np.isnan(ap):
                    out[f"AP_{name}@{t:g}"] = ap
                    aps.append(ap)
            out[f"mAP_{self.iou_type}@{t:g}"] = float(np.mean(aps)) if aps else 0.0
        return out
