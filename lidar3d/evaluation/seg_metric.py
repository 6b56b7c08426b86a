"""Semantic segmentation metric: per-class IoU from a confusion matrix, mean IoU, overall accuracy.

Each sample is reduced to a ``[K, K]`` confusion matrix (rows: ground truth, columns: prediction),
which is small and picklable, so results from several processes simply add up. Points whose ground
truth is the ignore index (-1) do not count. A class that appears neither in the ground truth nor in
the predictions of the whole evaluation set has no IoU: it is left out of the mean and of the
returned dict (``table()`` shows it as ``-``).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import torch

from ..registry import METRICS
from .base import BaseMetric


def _to_numpy(x: Any) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    return np.asarray(x)


def confusion_matrix(gt: np.ndarray, pred: np.ndarray, num_classes: int, ignore_index: int = -1) -> np.ndarray:
    """``[K, K]`` int64 counts of (gt, pred) pairs; entries with ``gt == ignore_index`` are skipped."""
    gt = np.asarray(gt, dtype=np.int64).reshape(-1)
    pred = np.asarray(pred, dtype=np.int64).reshape(-1)
    if gt.shape != pred.shape:
        raise ValueError(f"confusion_matrix: {gt.size} ground-truth labels but {pred.size} predictions")
    keep = gt != ignore_index
    gt, pred = gt[keep], pred[keep]
    for name, arr in (("ground-truth", gt), ("predicted", pred)):
        if arr.size and (arr.min() < 0 or arr.max() >= num_classes):
            raise ValueError(f"confusion_matrix: {name} label {int(arr.min() if arr.min() < 0 else arr.max())} "
                             f"is outside [0, {num_classes})")
    return np.bincount(gt * num_classes + pred, minlength=num_classes * num_classes).reshape(
        num_classes, num_classes)


def iou_from_confusion(conf: np.ndarray) -> np.ndarray:
    """Per-class IoU ``tp / (tp + fp + fn)``; NaN for a class absent from both gt and predictions."""
    conf = conf.astype(np.float64)
    tp = np.diag(conf)
    union = conf.sum(0) + conf.sum(1) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, tp / np.maximum(union, 1e-12), np.nan)


@METRICS.register()
class SegMetric(BaseMetric):
    """mIoU over every point of every sample (ScanNet/S3DIS convention: IoU of the summed confusion).

    ``predictions[i]['pts_semantic_mask']`` is compared with the sample's ``pts_semantic_mask``
    (in a batch: the concatenated mask, split by the points' batch column). ``classes`` names the
    classes for the per-class keys ``IoU/<name>``; ``num_classes`` alone also works.
    """

    primary = "mIoU"

    def __init__(self, classes: Optional[Sequence[str]] = None, num_classes: Optional[int] = None,
                 ignore_index: int = -1):
        super().__init__()
        if classes is None and num_classes is None:
            raise ValueError("SegMetric needs classes=(names...) or num_classes=K")
        self.classes = tuple(classes) if classes is not None else tuple(f"class_{i}" for i in range(num_classes))
        if num_classes is not None and num_classes != len(self.classes):
            raise ValueError(f"SegMetric: num_classes={num_classes} but {len(self.classes)} class names given")
        self.num_classes = len(self.classes)
        self.ignore_index = int(ignore_index)

    @staticmethod
    def _split_gt(batch: Dict[str, Any], num_samples: int) -> List[np.ndarray]:
        if "pts_semantic_mask" not in batch:
            raise KeyError("SegMetric: the batch has no 'pts_semantic_mask' (ground-truth labels)")
        gt = batch["pts_semantic_mask"]
        if isinstance(gt, (list, tuple)):
            return [_to_numpy(g) for g in gt]
        gt = _to_numpy(gt)
        points = batch.get("points")
        if points is None or isinstance(points, (list, tuple)):
            if num_samples != 1:
                raise KeyError("SegMetric: a batch of several samples needs collated 'points' "
                               "(with the batch column) to split the concatenated labels")
            return [gt]
        counts = np.bincount(_to_numpy(points)[:, 0].astype(np.int64), minlength=num_samples)[:num_samples]
        return np.split(gt, np.cumsum(counts)[:-1])

    def process(self, predictions: List[Dict[str, Any]], batch: Dict[str, Any]) -> None:
        gts = self._split_gt(batch, len(predictions))
        if len(gts) != len(predictions):
            raise ValueError(f"SegMetric: {len(predictions)} predictions but {len(gts)} ground-truth samples")
        for i, (pred, gt) in enumerate(zip(predictions, gts)):
            if "pts_semantic_mask" not in pred:
                raise KeyError(f"SegMetric: prediction {i} has no 'pts_semantic_mask'")
            p = _to_numpy(pred["pts_semantic_mask"])
            if p.shape != gt.shape:
                raise ValueError(f"SegMetric: sample {i} has {gt.size} labelled points but {p.size} predictions")
            self.results.append(confusion_matrix(gt, p, self.num_classes, self.ignore_index))

    def compute(self, results: List[np.ndarray]) -> Dict[str, float]:
        conf = np.zeros((self.num_classes, self.num_classes), dtype=np.int64)
        for r in results:
            conf += r
        iou = iou_from_confusion(conf)
        total = conf.sum()
        out = {"mIoU": float(np.nanmean(iou)) if np.isfinite(iou).any() else 0.0,
               "acc": float(np.trace(conf) / total) if total else 0.0}
        for name, v in zip(self.classes, iou):
            if np.isfinite(v):  # absent classes have no IoU; leaving them out keeps logs valid JSON
                out[f"IoU/{name}"] = float(v)
        return out

    def table(self, metrics: Dict[str, float]) -> str:
        """Markdown table of per-class IoU (in %) for a dict returned by :meth:`compute`."""
        lines = ["| class | IoU (%) |", "|---|---|"]
        for name in self.classes:
            v = metrics.get(f"IoU/{name}", float("nan"))
            lines.append(f"| {name} | {'-' if np.isnan(v) else f'{100 * v:.1f}'} |")
        lines.append(f"| **mean** | **{100 * metrics['mIoU']:.1f}** |")
        return "\n".join(lines) + "\n"


METRICS.register(name="mIoU", obj=SegMetric)
