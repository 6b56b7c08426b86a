"""Pseudo-labels and training targets for one dataset sample (Sim3DLidar or JRDB layout).

:func:`label_sample` reads the image person boxes of a sample (the detector's, or the 2D annotations
for the table 5.2 ablation), its camera (:func:`.cameras.camera_from_meta`) and the last 2D-laser scan,
and returns the pseudo person centres plus per-beam targets (thesis 5.4.1). :func:`true_point_classes`
gives the ground-truth per-beam classes that TPR / TNR are measured against.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np
import torch

from .cameras import camera_from_meta
from .pseudo_labels import PseudoLabelConfig, pseudo_label_targets, pseudo_labels_with_camera, scan_to_xy

SOURCES = ("detections", "annotations")


@dataclass
class TargetConfig:
    """Thesis 5.4.1: positives < 0.4 m of a pseudo centre, regression < 0.8 m, >= 5 supporting points."""
    pos_radius: float = 0.4
    reg_radius: float = 0.8
    min_points: int = 5


@dataclass
class FrameLabels:
    centers: np.ndarray        # [K, 2] m, laser frame: pseudo-labels that passed every filter
    cls: np.ndarray            # int64 [P]: 1 person, 0 background, -1 ignored
    reg_mask: np.ndarray       # bool [P]: beams with a regression target
    background: np.ndarray     # bool [P]
    num_boxes: int             # image boxes offered
    num_kept_boxes: int        # boxes that gave a centre (before the min-points filter)
    extra: Dict[str, Any] = field(default_factory=dict)


def image_boxes(sample: Dict[str, Any], source: str = "detections") -> Tuple[np.ndarray, np.ndarray]:
    """Person boxes ``[M, 4]`` (x1, y1, x2, y2 px) and scores ``[M]`` of a sample."""
    if source not in SOURCES:
        raise ValueError(f"pseudo-label source must be one of {SOURCES}, got {source!r}")
    meta = sample.get("meta", {})
    if source == "annotations":
        if "gt_bboxes_2d" not in sample:
            raise KeyError(f"sample {meta.get('frame_id', meta.get('sample_idx'))} has no 'gt_bboxes_2d' "
                           f"(2D annotations) for source='annotations'")
        boxes = np.asarray(sample["gt_bboxes_2d"], dtype=np.float32).reshape(-1, 4)
        return boxes, np.ones(len(boxes), dtype=np.float32)
    det = meta.get("image_detections", meta.get("detections_2d"))
    if det is None:
        raise KeyError(f"sample {meta.get('frame_id', meta.get('sample_idx'))} has no image detections "
                       f"(meta['image_detections'] or meta['detections_2d'])")
    return (np.asarray(det["boxes"], dtype=np.float32).reshape(-1, 4),
            np.asarray(det["scores"], dtype=np.float32).reshape(-1))


def label_sample(sample: Dict[str, Any], source: str = "detections", cfg: Optional[PseudoLabelConfig] = None,
                 targets: Optional[TargetConfig] = None, jrdb_laser_z: float = -0.5) -> FrameLabels:
    """Pseudo-labels of the last scan of ``sample`` (keys ``scans [T, P]``, ``scan_angles``, ``meta``)."""
    targets = targets or TargetConfig()
    if "scans" not in sample or "scan_angles" not in sample:
        raise KeyError(f"pseudo-labelling needs 'scans' and 'scan_angles'; sample has {sorted(sample)}")
    meta = sample.get("meta", {})
    scans = torch.as_tensor(np.asarray(sample["scans"]), dtype=torch.float32)
    ranges = scans.reshape(-1, scans.shape[-1])[-1]
    angles = torch.as_tensor(np.asarray(sample["scan_angles"]), dtype=torch.float32)
    boxes, scores = image_boxes(sample, source)
    camera = camera_from_meta(meta, jrdb_laser_z)
    out = pseudo_labels_with_camera(ranges, angles, torch.as_tensor(boxes), torch.as_tensor(scores), camera,
                                    0.0, cfg)      # calibrations here map from the laser frame itself
    xy = scan_to_xy(ranges, angles)
    cls, reg_mask, _ = pseudo_label_targets(xy, out.centers, out.background, targets.pos_radius,
                                            targets.reg_radius, targets.min_points)
    if out.centers.shape[0]:
        support = (torch.cdist(out.centers, xy) < targets.pos_radius).sum(1) >= targets.min_points
    else:
        support = torch.zeros(0, dtype=torch.bool)
    return FrameLabels(centers=out.centers[support].numpy().astype(np.float32), cls=cls.numpy(),
                       reg_mask=reg_mask.numpy(), background=out.background.numpy(), num_boxes=len(boxes),
                       num_kept_boxes=int(out.kept_boxes.sum()))


def true_point_classes(sample: Dict[str, Any], pos_radius: float = 0.4) -> np.ndarray:
    """Ground-truth per-beam classes ``[P]`` of the last scan: 1 within ``pos_radius`` of an annotated
    person centre (``gt_centers``), else 0 (the detector's own target rule)."""
    ranges = torch.as_tensor(np.asarray(sample["scans"]), dtype=torch.float32).reshape(-1, len(sample["scan_angles"]))[-1]
    xy = scan_to_xy(ranges, torch.as_tensor(np.asarray(sample["scan_angles"]), dtype=torch.float32))
    gt = torch.as_tensor(np.asarray(sample.get("gt_centers", np.zeros((0, 2)))), dtype=torch.float32).reshape(-1, 2)
    if gt.shape[0] == 0:
        return np.zeros(len(xy), dtype=np.int64)
    return (torch.cdist(xy, gt).min(1).values < pos_radius).long().numpy()
