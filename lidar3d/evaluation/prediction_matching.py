"""True / false positives and missed ground truth of one sample, by the matching rule of the metric a
config evaluates with (for drawing predictions, ``tools/visualize.py``).

Detections below the score threshold are dropped first; the rest are matched within each class:

* ``kitti`` (KittiMetric): BEV rotated IoU above the devkit's class threshold (Car 0.7, Pedestrian and
  Cyclist 0.5, ``DEFAULT_MIN_OVERLAP``); each ground-truth box in turn takes its best-overlapping
  unassigned detection, as the devkit's counting pass does at one score threshold. The difficulty
  levels, DontCare regions and neighbour classes (Van, Person_sitting) are not applied: every
  ground-truth box of the class counts.
* ``box_ap`` (BoxAP, ScanNetDetMetric): the VOC rule of :func:`.box_ap.match_detections` at the
  metric's first IoU threshold and IoU type (BEV, 3D or axis-aligned), IoU >= the threshold, or above
  it where the metric is ``strict`` (ScanNet).
* ``jrdb`` (JRDBMetric): :func:`.detection_ap.greedy_match` with the metric's first kind (3D IoU > 0.3,
  BEV IoU > 0.3 or centre distance < 0.5 m); no ground truth is ignored.
* ``nuscenes`` (NuScenesMetric): greedy by score to the nearest unmatched box with centre distance
  below 2 m (the middle of the devkit's 0.5 / 1 / 2 / 4 m thresholds).
* ``distance`` (DistanceAP): the reference maximum matching of :func:`.ap_2d.match_frames` within the
  radius (0.5 m by default) for 2D centres.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np
import torch
from ..ops.boxes import axis_aligned_iou_3d, box_iou_3d, box_iou_bev
from .box_ap import match_detections
from .detection_ap import greedy_match
from .ap_2d import match_frames
from .kitti_ap import DEFAULT_MIN_OVERLAP

RULES = ("kitti", "box_ap", "jrdb", "nuscenes", "distance")
_METRIC_RULE = {"KittiMetric": "kitti", "BoxAP": "box_ap", "ScanNetDetMetric": "box_ap", "JRDBMetric": "jrdb",
                "NuScenesMetric": "nuscenes", "DistanceAP": "distance"}


@dataclass
class MatchRule:
    """``kind`` (one of RULES); ``threshold``: IoU, or metres for centre distances (None: the kind's
    default); ``iou_type``: 'bev', '3d', 'axis_aligned' or 'centroid'; ``strict``: box_ap needs IoU
    above the threshold instead of at least it."""

    kind: str
    threshold: Optional[float] = None
    iou_type: str = "bev"
    strict: bool = False

    def describe(self, class_name: Optional[str] = None) -> str:
        """A short legend text, e.g. ``BEV IoU >= 0.5`` or ``centre < 0.5 m``."""
        if self.kind == "kitti" and self.threshold is None:
            return "BEV IoU > 0.7 car, 0.5 ped./cyc."
        thr = self.class_threshold(class_name)
        if self.iou_type == "centroid":
            return f"centre < {thr:g} m"
        op = ">=" if self.kind == "box_ap" and not self.strict else ">"
        name = {"bev": "BEV", "3d": "3D", "axis_aligned": "axis-aligned 3D"}[self.iou_type]
        return f"{name} IoU {op} {thr:g}"

    def class_threshold(self, class_name: Optional[str]) -> float:
        if self.threshold is not None:
            return float(self.threshold)
        if self.kind == "kitti":

            return float(DEFAULT_MIN_OVERLAP.get(str(class_name), 0.7))
        return {"nuscenes": 2.0, "distance": 0.5, "jrdb": 0.3, "box_ap": 0.25}[self.kind]


def matching_rule(evaluator_cfg: Any, threshold: Optional[float] = None, centers: bool = False) -> MatchRule:
    """The rule of the first evaluator of a config (a dict with ``type``, or a list of them) that has one;
    ``threshold`` overrides its IoU (or radius). Without an evaluator (a dataset-only config): DistanceAP's
    0.5 m for 2D centres (``centers=True``), BoxAP's BEV IoU 0.5 for boxes."""
    if not evaluator_cfg:
        return MatchRule("distance", 0.5 if threshold is None else float(threshold), "centroid") if centers else \
            MatchRule("box_ap", 0.5 if threshold is None else float(threshold), "bev")
    cfgs = evaluator_cfg if isinstance(evaluator_cfg, (list, tuple)) else [evaluator_cfg]
    for cfg in cfgs:
        cfg = dict(cfg or {})
        kind = _METRIC_RULE.get(cfg.get("type"))
        if kind == "kitti":
            return MatchRule("kitti", threshold, "bev")
        if kind == "box_ap":
            thr = list(cfg.get("iou_thresholds", (0.25, 0.5)))[0]
            scannet = cfg["type"] == "ScanNetDetMetric"
            iou = cfg.get("iou_type", "axis_aligned" if scannet else "bev")
            return MatchRule("box_ap", float(threshold if threshold is not None else thr), iou,
                             bool(cfg.get("strict", scannet)))
        if kind == "jrdb":
            first = list(cfg.get("kinds", ("box",)))[0]
            iou = {"box": "3d", "bev": "bev", "centroid": "centroid"}[first]
            thr = cfg.get("centroid_radius", 0.5) if first == "centroid" else cfg.get("iou_threshold", 0.3)
            return MatchRule("jrdb", float(threshold if threshold is not None else thr), iou)
        if kind == "nuscenes":
            return MatchRule("nuscenes", threshold, "centroid")
        if kind == "distance":
            radii = list(cfg.get("radii", (0.3, 0.5)))
            return MatchRule("distance", float(threshold if threshold is not None else
                                               (0.5 if 0.5 in radii else radii[-1])), "centroid")
    types = [dict(c or {}).get("type") for c in cfgs]
    raise KeyError(f"no matching rule for evaluators {types}; known: {sorted(_METRIC_RULE)}")


def _overlap(iou_type: str, det: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Quality ``[D, G]``, higher is better: IoU, or minus the xy centre distance for 'centroid'."""
    if len(det) == 0 or len(gt) == 0:
        return np.zeros((len(det), len(gt)))
    if iou_type == "centroid":
        return -np.linalg.norm(det[:, None, :2] - gt[None, :, :2], axis=2)

    fn = dict(bev=box_iou_bev, axis_aligned=axis_aligned_iou_3d).get(iou_type, box_iou_3d)
    a = torch.as_tensor(np.asarray(det, dtype=np.float64)[:, :7])
    b = torch.as_tensor(np.asarray(gt, dtype=np.float64)[:, :7])
    return fn(a, b).numpy()


def _kitti_assign(ov: np.ndarray, thr: float) -> Tuple[np.ndarray, np.ndarray]:
    """Each GT (column) in turn takes its best-overlapping unassigned detection with overlap > thr."""
    d, g = ov.shape
    tp, matched = np.zeros(d, dtype=bool), np.zeros(g, dtype=bool)
    for j in range(g):  # sequential by nature: a taken detection is gone for the later GTs
        cand = np.where(~tp & (ov[:, j] > thr), ov[:, j], -np.inf)
        if d and np.isfinite(cand.max()):
            tp[int(np.argmax(cand))] = True
            matched[j] = True
    return tp, matched


def match_boxes(rule: MatchRule, det_boxes, det_scores, det_labels, gt_boxes, gt_labels,
                class_names: Optional[Sequence[str]] = None, score_thr: float = 0.0) -> Dict[str, np.ndarray]:
    """``keep [D]`` (score >= score_thr), ``tp [D]`` (a kept detection matched), ``gt_matched [G]``.

    Boxes ``[K, 7+]`` (LiDAR frame), labels index ``class_names`` (needed for KITTI's per-class IoU).
    A kept detection that is not ``tp`` is a false positive; a GT that is not matched is missed.
    """

    det_boxes = np.asarray(det_boxes, dtype=np.float64)
    det_scores = np.asarray(det_scores, dtype=np.float64).reshape(-1)
    det_boxes = det_boxes.reshape(len(det_scores), -1) if len(det_scores) else np.zeros((0, 7))
    det_labels = np.asarray(det_labels, dtype=np.int64).reshape(-1)
    gt_boxes = np.asarray(gt_boxes, dtype=np.float64)
    gt_labels = np.asarray(gt_labels, dtype=np.int64).reshape(-1)
    gt_boxes = gt_boxes.reshape(len(gt_labels), -1) if len(gt_labels) else np.zeros((0, 7))
    keep = det_scores >= score_thr
    tp = np.zeros(len(det_scores), dtype=bool)
    gt_matched = np.zeros(len(gt_labels), dtype=bool)
    for c in np.union1d(det_labels[keep], gt_labels):
        di = np.flatnonzero(keep & (det_labels == c))
        gi = np.flatnonzero(gt_labels == c)
        if len(di) == 0 or len(gi) == 0:
            continue
        name = class_names[c] if class_names is not None and 0 <= c < len(class_names) else None
        thr = rule.class_threshold(name)
        order = di[np.argsort(-det_scores[di], kind="stable")]
        q = _overlap(rule.iou_type, det_boxes[order], gt_boxes[gi])           # [D_c, G_c]
        if rule.kind == "kitti":
            t, m = _kitti_assign(q, thr)
        elif rule.kind == "box_ap":
            t = match_detections(q, det_scores[order], thr, rule.strict)
            m = np.zeros(len(gi), dtype=bool)
            m[q[t].argmax(1)] = True
        else:
            t, _ = greedy_match(q, -thr if rule.iou_type == "centroid" else thr)
            m = _greedy_owners(q, t, -thr if rule.iou_type == "centroid" else thr)
        tp[order] = t
        gt_matched[gi] = m
    return dict(keep=keep, tp=tp, gt_matched=gt_matched)


def _greedy_owners(q: np.ndarray, tp: np.ndarray, thr: float) -> np.ndarray:
    """The GTs that :func:`greedy_match` (default mode, no ignored GT) gave to its true positives."""
    matched = np.zeros(q.shape[1], dtype=bool)
    for i in np.flatnonzero(tp):  # replays the same sequential choice
        j = int(np.argmax(np.where(matched, -np.inf, q[i])))
        matched[j] = True
    return matched


def match_centers(det_centers, det_scores, gt_centers, radius: float = 0.5, score_thr: float = 0.0
                  ) -> Dict[str, np.ndarray]:
    """2D centres (m): ``keep``, ``tp`` by the DROW / DR-SPAAM reference matching, ``gt_matched``.

    ``tp`` marks the detections whose acceptance (in rank order) raised the frame's maximum matching;
    those detections form one maximum matching, solved here to find the matched ground truth.
    """
    from scipy.optimize import linear_sum_assignment


    det_centers = np.asarray(det_centers, dtype=np.float64).reshape(-1, 2)
    det_scores = np.asarray(det_scores, dtype=np.float64).reshape(-1)
    gt_centers = np.asarray(gt_centers, dtype=np.float64).reshape(-1, 2)
    keep = det_scores >= score_thr
    tp = np.zeros(len(det_scores), dtype=bool)
    gt_matched = np.zeros(len(gt_centers), dtype=bool)
    ki = np.flatnonzero(keep)
    if len(ki) and len(gt_centers):
        _, t, _ = match_frames([det_centers[ki]], [det_scores[ki]], [gt_centers], radius)
        tp[ki] = t
        if t.any():
            dist = np.linalg.norm(det_centers[ki[t]][:, None] - gt_centers[None], axis=2)
            within = dist <= float(np.float32(radius))
            rows, cols = linear_sum_assignment(np.where(within, dist, 1e6))
            gt_matched[cols[within[rows, cols]]] = True
    return dict(keep=keep, tp=tp, gt_matched=gt_matched)
