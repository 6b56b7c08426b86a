"""KITTI 3D object AP, computed the way the official devkit does (``cpp/evaluate_object.cpp`` of the
3D object benchmark and its Python port ``kitti_object_eval_python``, which MMDetection3D and OpenPCDet
report on val). Some older forks of ``evaluate_object_3d_offline.cpp`` ignore a GT box only below the
minimum height; the devkit ignores it at that height too, and so does this module.

Per class (Car/Pedestrian/Cyclist, IoU 0.7/0.5/0.5), difficulty (Easy/Moderate/Hard: minimum 2D box
height 40/25/25 px, maximum occlusion 0/1/2, maximum truncation 0.15/0.30/0.50) and metric (BEV,
3D rotated IoU):

* GT of the class inside the difficulty count: 2D box height strictly above the minimum (a 40.00 px
  box is not easy), occlusion and truncation at most the maxima. GT of the class outside it, and the
  neighbour classes (Van for Car, Person_sitting for Pedestrian, at every difficulty), are *ignored*:
  matching them is neither TP nor FP. Detections whose 2D box height, truncated to whole pixels, is
  below the minimum (a 25.00 px box counts at moderate) are ignored the same way, whatever their class.
* A first matching pass (each GT takes its best-scoring overlapping detection) collects TP scores;
  41 score thresholds are chosen from them at evenly spaced recall positions.
* At every threshold a second pass (each GT takes its best-overlapping detection) counts TP/FP/FN.
  ``DontCare`` rows never count as GT. For the image (``'2d'``) metric, unmatched detections covering a
  DontCare region (intersection over detection area above the class threshold) are not false
  positives; for BEV/3D the devkit computes that overlap with the DontCare placeholder box (location
  -1000 m), which is always 0, so DontCare regions do not remove BEV/3D false positives here either.
  Precision is made monotone over recall.
* AP|R40 averages precision at recall 1/40..40/40, AP|R11 at 0, 0.1, ..., 1.0 (values in percent).

The matching loops over the GTs of a frame only; thresholds and detections are vectorised.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence

import numpy as np
import torch

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import BOX_KEYS, LABEL_KEYS, SCORE_KEYS, get_field, to_numpy
from ..ops.boxes import box_iou_3d, box_iou_bev
from ..datasets.kitti_label import camera_boxes_to_lidar
from .kitti_result_writer import predictions_to_kitti_annos, write_kitti_results

MIN_HEIGHT = (40, 25, 25)
MAX_OCCLUSION = (0, 1, 2)
MAX_TRUNCATION = (0.15, 0.30, 0.50)
DIFFICULTIES = ("easy", "moderate", "hard")
DEFAULT_MIN_OVERLAP = {"Car": 0.7, "Pedestrian": 0.5, "Cyclist": 0.5, "Van": 0.7, "Truck": 0.7,
                       "Person_sitting": 0.5, "Tram": 0.7, "Misc": 0.7}
NEIGHBOUR_CLASS = {"car": "van", "pedestrian": "person_sitting"}
NUM_SAMPLE_POINTS = 41


def _image_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of 2D boxes ``a [G, 4]`` and ``b [D, 4]`` (l, t, r, b pixels): ``[G, D]``."""
    inter = _box_overlap_on_first(a, b) * ((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]))[:, None]
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = ((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]))[:, None] + area_b[None, :] - inter
    return inter / np.maximum(union, 1e-12)


def _overlaps(gt: Dict, dt: Dict, metric: str) -> np.ndarray:
    """GT x detection overlaps ``[G, D]`` for ``metric`` in ``'2d'`` (image IoU), ``'bev'``, ``'3d'``."""

    if metric == "2d":
        return _image_iou(np.asarray(gt["bbox"], dtype=np.float64).reshape(-1, 4),
                          np.asarray(dt["bbox"], dtype=np.float64).reshape(-1, 4))
    gt_boxes, dt_boxes = gt["boxes_lidar"], dt["boxes_lidar"]
    if len(gt_boxes) == 0 or len(dt_boxes) == 0:
        return np.zeros((len(gt_boxes), len(dt_boxes)))
    a = torch.as_tensor(np.asarray(gt_boxes, dtype=np.float64)[:, :7])
    b = torch.as_tensor(np.asarray(dt_boxes, dtype=np.float64)[:, :7])
    fn = box_iou_bev if metric == "bev" else box_iou_3d
    return fn(a, b).numpy()


def _box_overlap_on_first(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection of 2D boxes ``a [D, 4]`` and ``b [C, 4]`` over the area of ``a``: ``[D, C]``."""
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    area = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    return inter / np.maximum(area[:, None], 1e-12)


def _clean(gt: Dict, dt: Dict, cls: str, diff: int):
    """Ignore flags (0 count, 1 ignored, -1 other class) for GT and detections, and DontCare boxes."""
    cls_l = cls.lower()
    gt_names = np.char.lower(gt["name"].astype(str))
    height = gt["bbox"][:, 3] - gt["bbox"][:, 1]
    same = gt_names == cls_l
    neighbour = gt_names == NEIGHBOUR_CLASS.get(cls_l, "\0")
    hard = (gt["occluded"] > MAX_OCCLUSION[diff]) | (gt["truncated"] > MAX_TRUNCATION[diff]) | \
           (height <= MIN_HEIGHT[diff])
    ig_gt = np.full(len(gt_names), -1, dtype=np.int64)
    ig_gt[neighbour | (same & hard)] = 1
    ig_gt[same & ~hard] = 0
    dc = gt["bbox"][gt_names == "dontcare"]
    dt_names = np.char.lower(dt["name"].astype(str))
    dt_height = np.trunc(np.abs(dt["bbox"][:, 3] - dt["bbox"][:, 1]))   # the devkit stores it as int32
    ig_dt = np.where(dt_names == cls_l, 0, -1)
    ig_dt[dt_height < MIN_HEIGHT[diff]] = 1
    return ig_gt, ig_dt, dc


def _first_pass(ov, ig_gt, ig_dt, scores, min_overlap) -> List[float]:
    """Scores of the TP detections when every GT takes its best-scoring overlapping detection."""
    assigned = np.zeros(len(scores), dtype=bool)
    out = []
    for i in np.flatnonzero(ig_gt != -1):
        cand = ~assigned & (ig_dt != -1) & (ov[i] > min_overlap)
        if not cand.any():
            continue
        j = int(np.argmax(np.where(cand, scores, -np.inf)))
        assigned[j] = True
        if ig_gt[i] == 0 and ig_dt[j] == 0:
            out.append(float(scores[j]))
    return out


def _second_pass(ov, ig_gt, ig_dt, scores, dt_bbox, dc, thresholds, min_overlap):
    """TP/FP/FN ``[T]`` at every score threshold at once."""
    t, d = len(thresholds), len(scores)
    below = scores[None, :] < thresholds[:, None]                    # [T, D] ignored by threshold
    assigned = np.zeros((t, d), dtype=bool)
    tp = np.zeros(t, dtype=np.int64)
    fn = np.zeros(t, dtype=np.int64)
    rows = np.arange(t)
    if d == 0 or t == 0:
        return tp, np.zeros(t, dtype=np.int64), fn + int((ig_gt == 0).sum())
    for i in np.flatnonzero(ig_gt != -1):
        cand = ~assigned & ~below & (ov[i] > min_overlap)[None, :]
        normal = cand & (ig_dt == 0)[None, :]
        ignored = cand & (ig_dt == 1)[None, :]
        has_n, has_i = normal.any(1), ignored.any(1)
        j = np.where(has_n, np.argmax(np.where(normal, ov[i][None, :], -np.inf), axis=1), np.argmax(ignored, axis=1))
        found = has_n | has_i
        assigned[rows[found], j[found]] = True
        if ig_gt[i] == 0:
            tp += found & has_n
            fn += ~found
    free = ~assigned & ~below & (ig_dt == 0)[None, :]
    if len(dc) and d:
        covers = (_box_overlap_on_first(dt_bbox, dc) > min_overlap).any(1)   # [D]
        free &= ~covers[None, :]
    fp = free.sum(1)
    return tp, fp, fn


def _thresholds(scores: List[float], num_gt: int) -> np.ndarray:
    """Score thresholds at the 41 evenly spaced recall positions the devkit samples."""
    scores = np.sort(np.asarray(scores))[::-1]
    out, current = [], 0.0
    for i, s in enumerate(scores):
        left = (i + 1) / num_gt
        right = (i + 2) / num_gt if i < len(scores) - 1 else left
        if (right - current) < (current - left) and i < len(scores) - 1:
            continue
        out.append(s)
        current += 1.0 / (NUM_SAMPLE_POINTS - 1)
    return np.asarray(out, dtype=np.float64)


def kitti_eval(gt_annos: Sequence[Dict], dt_annos: Sequence[Dict], classes=("Car", "Pedestrian", "Cyclist"),
               metrics=("bev", "3d"), min_overlaps: Optional[Dict[str, float]] = None) -> Dict[str, float]:
    """KITTI AP for every class, difficulty, metric (``'2d'`` image boxes, ``'bev'``, ``'3d'``), as
    ``{'Car_3d_moderate_R40': 76.1, ...}`` (percent).

    Each GT anno has ``name, truncated, occluded, bbox [M, 4], boxes_lidar [M, 7]`` (DontCare rows
    included); each detection anno has ``name, bbox [K, 4], boxes_lidar [K, 7], score [K]``.
    A class with no counting GT gets ``nan``.
    """
    if len(gt_annos) != len(dt_annos):
        raise ValueError(f"kitti_eval: {len(gt_annos)} GT frames but {len(dt_annos)} detection frames")
    thr = dict(DEFAULT_MIN_OVERLAP, **(min_overlaps or {}))
    out: Dict[str, float] = {}
    for metric in metrics:
        if metric not in ("2d", "bev", "3d"):
            raise KeyError(f"kitti_eval: unknown metric {metric!r} (2d, bev, 3d)")
        ovs = [_overlaps(g, d, metric) for g, d in zip(gt_annos, dt_annos)]
        for cls in classes:
            for diff, dname in enumerate(DIFFICULTIES):
                cleaned = [_clean(g, d, cls, diff) for g, d in zip(gt_annos, dt_annos)]
                num_gt = int(sum((c[0] == 0).sum() for c in cleaned))
                key = f"{cls}_{metric}_{dname}"
                if num_gt == 0:
                    out[key + "_R40"] = out[key + "_R11"] = float("nan")
                    continue
                tp_scores = []
                for ov, (ig_gt, ig_dt, _), d in zip(ovs, cleaned, dt_annos):
                    tp_scores += _first_pass(ov, ig_gt, ig_dt, d["score"], thr[cls])
                thresholds = _thresholds(tp_scores, num_gt)
                tp = np.zeros(len(thresholds), dtype=np.int64)
                fp, fn = tp.copy(), tp.copy()
                for ov, (ig_gt, ig_dt, dc), d in zip(ovs, cleaned, dt_annos):
                    dc = dc if metric == "2d" else dc[:0]
                    a, b, c = _second_pass(ov, ig_gt, ig_dt, d["score"], d["bbox"], dc, thresholds, thr[cls])
                    tp += a
                    fp += b
                    fn += c
                precision = np.zeros(NUM_SAMPLE_POINTS)
                if len(thresholds):
                    precision[:len(thresholds)] = tp / np.maximum(tp + fp, 1)
                precision = np.maximum.accumulate(precision[::-1])[::-1]
                out[key + "_R40"] = float(precision[1:].sum() / 40 * 100)
                out[key + "_R11"] = float(precision[::4].sum() / 11 * 100)
    return out


def _as_boxes(boxes: np.ndarray) -> np.ndarray:
    boxes = np.asarray(boxes, dtype=np.float64)
    return boxes.reshape(-1, boxes.shape[-1]) if boxes.ndim == 2 else boxes.reshape(-1, 7)


def _gt_annos_from_sample(boxes, labels, meta, classes) -> Dict:
    """GT annos for the metric: the dataset's full KITTI label table, or (no table) all-easy boxes."""

    annos = meta.get("annos") if isinstance(meta, dict) else None
    if annos is not None and "calib" in meta:
        annos = dict(annos)
        valid = annos["name"] != "DontCare"
        lidar = np.zeros((len(annos["name"]), 7))
        if valid.any():
            lidar[valid] = camera_boxes_to_lidar(annos["dimensions"][valid], annos["location"][valid],
                                                 annos["rotation_y"][valid], meta["calib"])
        annos["boxes_lidar"] = lidar
        return annos
    boxes = _as_boxes(to_numpy(boxes))
    labels = to_numpy(labels).reshape(-1)
    m = len(boxes)
    return dict(name=np.asarray([classes[i] for i in labels], dtype="<U16"), truncated=np.zeros(m),
                occluded=np.zeros(m, dtype=np.int64), bbox=np.tile([0.0, 0.0, 100.0, 100.0], (m, 1)),
                boxes_lidar=boxes[:, :7])


@METRICS.register()
class KittiMetric(BaseMetric):
    """KITTI BEV/3D AP (R40 and R11) per class and difficulty; headline: mean moderate 3D AP|R40.

    Predictions: one dict per sample with LiDAR boxes (``boxes_3d`` [K, 7]), ``scores_3d`` and
    ``labels_3d`` (indices into ``classes``). With ``result_dir`` set, KITTI submission files are
    written there too.
    """

    primary = "kitti/mAP_3d_moderate_R40"

    def __init__(self, classes: Sequence[str] = ("Car", "Pedestrian", "Cyclist"), metrics=("bev", "3d"),
                 min_overlaps: Optional[Dict[str, float]] = None, result_dir: Optional[str] = None):
        super().__init__()
        self.classes = tuple(classes)
        self.metrics = tuple(metrics)
        self.min_overlaps = min_overlaps
        self.result_dir = result_dir
        if "3d" not in self.metrics:
            self.primary = f"kitti/mAP_{self.metrics[0]}_moderate_R40"

    def process(self, predictions, batch) -> None:
        for i, pred in enumerate(predictions):
            meta = batch["meta"][i] if "meta" in batch else {}
            gt = _gt_annos_from_sample(batch["gt_boxes"][i], batch["gt_labels"][i], meta, self.classes)
            boxes = _as_boxes(get_field(pred, BOX_KEYS, what="boxes"))
            scores = get_field(pred, SCORE_KEYS, what="scores")
            labels = get_field(pred, LABEL_KEYS, what="labels")
            if "calib" in meta:
                dt = predictions_to_kitti_annos(boxes, scores, labels, self.classes, meta["calib"],
                                                meta.get("image_shape"))
                if self.result_dir:
                    write_kitti_results(self.result_dir, meta["frame_id"], dt)
            else:
                k = len(boxes)
                dt = dict(name=np.asarray([self.classes[j] for j in labels.reshape(-1)], dtype="<U16"),
                          bbox=np.tile([0.0, 0.0, 100.0, 100.0], (k, 1)), boxes_lidar=boxes[:, :7],
                          score=scores.reshape(-1).astype(np.float64))
            self.results.append(dict(gt=gt, dt=dt))

    def compute(self, results) -> Dict[str, float]:
        ap = kitti_eval([r["gt"] for r in results], [r["dt"] for r in results], self.classes, self.metrics,
                        self.min_overlaps)
        out = {f"kitti/{k}": v for k, v in ap.items()}
        for metric in self.metrics:
            for dname in DIFFICULTIES:
                vals = [ap[f"{c}_{metric}_{dname}_R40"] for c in self.classes]
                vals = [v for v in vals if not np.isnan(v)]
                out[f"kitti/mAP_{metric}_{dname}_R40"] = float(np.mean(vals)) if vals else float("nan")
        return out
