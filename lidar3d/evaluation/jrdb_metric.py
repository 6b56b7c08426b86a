"""JRDB person-detection AP of the thesis (chapter 6): AP_box, AP_BEV, AP_centroid.

* AP_box: 3D IoU > 0.3 (the JRDB threshold); AP_BEV: BEV rotated IoU > 0.3; AP_centroid: xy centre
  distance < 0.5 m. Each GT matches at most one detection (greedy by score, best unmatched GT).
* Settings: ``default`` counts GT boxes with >= 10 3D points (``meta['gt_num_points']``, or the
  synthetic world's ``meta['num_lidar_points']``; every box counts when neither is given),
  ``2d_visible`` GT boxes with >= 5 2D-laser points within 0.5 m of the centre
  (``meta['gt_num_laser_points']``). Other GT boxes are ignored: a detection matched to one is
  neither a true nor a false positive.
* Distance bins (thesis 6.3.2): GT counted only inside a 2 m window of range ``[d, d + 2)``, detections
  kept only within the window widened by the association radius (0.5 m) on both sides.
* Crowd bins: a GT's group size is the number of other GT boxes within 1.5 m (xy); each group size is
  evaluated on its own, the other GTs being ignored.

AP is the area under the monotone precision envelope (all points). Predictions give LiDAR boxes
(``boxes_3d [K, 7]``, base frame) or, for 2D detectors, ``centers [K, 2]`` in the base frame (centroid
AP only); scores in ``scores_3d`` / ``scores``.
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import numpy as np
import torch

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import BOX_KEYS, SCORE_KEYS, average_precision_from_matches, get_field, greedy_match, to_numpy
from ..ops.boxes import box_iou_3d, box_iou_bev

CENTER_KEYS = ("centers", "pred_centers", "centers_2d")


def _quality(kind: str, det: np.ndarray, gt: np.ndarray) -> np.ndarray:
    if len(det) == 0 or len(gt) == 0:
        return np.zeros((len(det), len(gt)))
    if kind == "centroid":
        return -np.linalg.norm(det[:, None, :2] - gt[None, :, :2], axis=2)

    fn = box_iou_3d if kind == "box" else box_iou_bev
    return fn(torch.as_tensor(det[:, :7], dtype=torch.float64), torch.as_tensor(gt[:, :7], dtype=torch.float64)).numpy()


def group_sizes(centres: np.ndarray, radius: float = 1.5) -> np.ndarray:
    """Number of other GT centres within ``radius`` metres of each GT centre ``[M, 2]``."""
    d = np.linalg.norm(centres[:, None, :2] - centres[None, :, :2], axis=2)
    return (d < radius).sum(1) - 1


def jrdb_ap(frames, kind: str, threshold: float, gt_count, det_keep=None) -> Dict[str, float]:
    """AP over frames. ``frames``: dicts with ``det [D, 7 or 2]``, ``scores [D]``, ``gt [G, 7]``;
    ``gt_count(frame) -> bool [G]`` says which GT count; ``det_keep(frame) -> bool [D]`` filters detections."""
    all_scores, all_tp, all_ign, num_gt = [], [], [], 0
    for f in frames:
        count = gt_count(f)
        num_gt += int(count.sum())
        keep = det_keep(f) if det_keep is not None else np.ones(len(f["scores"]), dtype=bool)
        scores, det = f["scores"][keep], f["det"][keep]
        order = np.argsort(-scores, kind="stable")
        q = _quality(kind, det[order], f["gt"])
        tp, ign = greedy_match(q, threshold, gt_ignore=~count)
        all_scores.append(scores[order])
        all_tp.append(tp)
        all_ign.append(ign)
    if not frames:
        return dict(ap=float("nan"), num_gt=0)
    ap, _, _ = average_precision_from_matches(np.concatenate(all_scores), np.concatenate(all_tp),
                                              np.concatenate(all_ign), num_gt)
    return dict(ap=ap if num_gt else float("nan"), num_gt=num_gt)


@METRICS.register()
class JRDBMetric(BaseMetric):
    """``jrdb/AP_{box,bev,centroid}_{default,2d_visible}`` (+ distance and crowd bins when configured).

    Args:
        distance_bins: window starts (m) for the sliding 2 m distance evaluation (AP_centroid), e.g.
            ``list(range(0, 20))``; None skips it.
        crowd_bins: group sizes to evaluate (AP_centroid), e.g. ``[0, 1, 2, 3, 4]``; None skips it.
    """

    primary = "jrdb/AP_box_default"

    def __init__(self, kinds: Sequence[str] = ("box", "bev", "centroid"),
                 settings: Sequence[str] = ("default", "2d_visible"), iou_threshold: float = 0.3,
                 centroid_radius: float = 0.5, min_points_3d: int = 10, min_laser_points: int = 5,
                 distance_bins: Optional[Sequence[float]] = None, distance_window: float = 2.0,
                 crowd_bins: Optional[Sequence[int]] = None, crowd_radius: float = 1.5):
        super().__init__()
        self.kinds, self.settings = tuple(kinds), tuple(settings)
        self.iou_threshold, self.radius = iou_threshold, centroid_radius
        self.min_points_3d, self.min_laser_points = min_points_3d, min_laser_points
        self.distance_bins, self.window = distance_bins, distance_window
        self.crowd_bins, self.crowd_radius = crowd_bins, crowd_radius
        if "box" not in self.kinds:
            self.primary = f"jrdb/AP_{self.kinds[0]}_{self.settings[0]}"

    def process(self, predictions, batch) -> None:
        for i, pred in enumerate(predictions):
            meta = batch["meta"][i]
            gt = to_numpy(batch["gt_boxes"][i]).astype(np.float64).reshape(-1, 7)
            boxes = get_field(pred, BOX_KEYS, default=np.zeros((0, 0)))
            if boxes.size == 0 and any(k in pred for k in CENTER_KEYS):
                det = get_field(pred, CENTER_KEYS).astype(np.float64).reshape(-1, 2)
            else:
                det = boxes.astype(np.float64).reshape(-1, 7) if boxes.size else np.zeros((0, 7))
            n3d = meta.get("gt_num_points", meta.get("num_lidar_points"))   # JRDB labels / the synthetic world
            n3d = np.asarray(np.full(len(gt), np.iinfo(np.int64).max) if n3d is None else n3d, dtype=np.int64)
            n2d = np.asarray(meta.get("gt_num_laser_points", np.full(len(gt), -1)), dtype=np.int64)
            self.results.append(dict(det=det, scores=get_field(pred, SCORE_KEYS, what="scores").astype(np.float64)
                                     .reshape(-1), gt=gt, n3d=n3d, n2d=n2d,
                                     groups=group_sizes(gt, self.crowd_radius) if len(gt) else np.zeros(0, np.int64)))

    def _valid(self, setting: str):
        if setting == "default":
            return lambda f: f["n3d"] >= self.min_points_3d
        if setting == "2d_visible":
            return lambda f: f["n2d"] >= self.min_laser_points
        raise KeyError(f"JRDBMetric: unknown setting {setting!r} (default, 2d_visible)")

    def _threshold(self, kind: str) -> float:
        return -self.radius if kind == "centroid" else self.iou_threshold

    def compute(self, results) -> Dict[str, float]:
        out: Dict[str, float] = {}
        for setting in self.settings:
            valid = self._valid(setting)
            for kind in self.kinds:
                if kind != "centroid" and any(f["det"].shape[1] == 2 for f in results if len(f["det"])):
                    continue    # 2D detectors only give centres
                r = jrdb_ap(results, kind, self._threshold(kind), valid)
                out[f"jrdb/AP_{kind}_{setting}"] = r["ap"]
                out[f"jrdb/num_gt_{setting}"] = float(r["num_gt"])
            for d in self.distance_bins or ():
                lo, hi = float(d), float(d) + self.window
                rng = lambda xy: np.hypot(xy[:, 0], xy[:, 1])  # noqa: E731
                r = jrdb_ap(results, "centroid", -self.radius,
                            lambda f: valid(f) & (rng(f["gt"]) >= lo) & (rng(f["gt"]) < hi),
                            lambda f: (rng(f["det"]) >= lo - self.radius) & (rng(f["det"]) < hi + self.radius))
                out[f"jrdb/AP_centroid_{setting}_dist_{lo:g}-{hi:g}"] = r["ap"]
                out[f"jrdb/num_gt_{setting}_dist_{lo:g}-{hi:g}"] = float(r["num_gt"])
            for g in self.crowd_bins or ():
                r = jrdb_ap(results, "centroid", -self.radius, lambda f: valid(f) & (f["groups"] == g))
                out[f"jrdb/AP_centroid_{setting}_group_{g}"] = r["ap"]
                out[f"jrdb/num_gt_{setting}_group_{g}"] = float(r["num_gt"])
        return out
