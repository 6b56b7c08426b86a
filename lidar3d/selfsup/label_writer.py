"""Pseudo-label a whole sequence / dataset and write the labels in JRDB's annotation layout.

The JSON mirrors ``labels/labels_3d/<seq>.json`` (``{"labels": {frame: [objects]}}`` with JRDB's
``box`` fields ``cx cy cz l w h rot_z`` and ``label_id 'pedestrian:k'``) so JRDB tooling reads it; a
pseudo-label is a 2D position, so its box gets the mean training person size and the laser height
(``box_size``, ``box_cz``), and ``attributes.num_points`` holds its supporting laser beams. The
per-frame training view (``"pseudo_labels": {frame: {centers, background}}``, laser frame) is what
:class:`.pseudo_label_dataset.PseudoLabelDataset` reads back. With ground truth, the TPR / TNR of the
per-beam targets (thesis table 5.2) are accumulated too.
"""
from __future__ import annotations

import os
from typing import Any, Dict, Iterable, Optional, Tuple

import numpy as np
import torch

from .frame_labels import TargetConfig, label_sample, true_point_classes
from .pseudo_label_dataset import frame_key
from .pseudo_labels import PseudoLabelConfig, label_rates, scan_to_xy
from ..utils import strict_json
from ..datasets.jrdb_calib import LASER_YAW
from .cameras import camera_from_meta

MEAN_PERSON_BOX = (0.9, 0.5, 1.7)    # l, w, h (m): the thesis's mean JRDB box footprint, typical height


def laser_to_output_frame(centers: np.ndarray, meta: Dict[str, Any]) -> np.ndarray:
    """Laser-frame centres ``[K, 2]`` -> the frame of the dataset's 3D labels (JRDB: the base frame)."""
    if str(meta.get("dataset", "")).lower() == "jrdb":
        c, s = np.cos(LASER_YAW), np.sin(LASER_YAW)
        return centers @ np.array([[c, -s], [s, c]]).T
    return centers


def annotation_distances_in_view(sample: Dict[str, Any], xy: torch.Tensor, jrdb_laser_z: float = -0.5,
                                 min_points: int = 5, radius: float = 0.5) -> np.ndarray:
    """Ranges (m) of the annotated people (``gt_centers``, laser frame) that the laser sees (at least
    ``min_points`` beams within ``radius`` m, the thesis's rule for JRDB's 2D annotations) and that
    project into the camera's image: the population pseudo-labels can come from (thesis fig. 5.3).
    ``xy [P, 2]``: the sample's last scan in the laser frame (m)."""
    gt = np.asarray(sample.get("gt_centers", np.zeros((0, 2))), dtype=np.float32).reshape(-1, 2)
    if not len(gt):
        return np.zeros(0)
    seen = ((torch.cdist(torch.as_tensor(gt), xy) < radius).sum(1) >= min_points).numpy()
    gt = gt[seen]
    if not len(gt):
        return np.zeros(0)
    camera = camera_from_meta(sample.get("meta", {}), jrdb_laser_z)
    uv, depth = camera.project(torch.as_tensor(np.c_[gt, np.zeros(len(gt), np.float32)]))
    W, H = camera.image_size
    uv, depth = uv.numpy(), depth.numpy()
    inside = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
    return np.hypot(gt[inside, 0], gt[inside, 1])


def label_dataset(dataset, source: str = "detections", cfg: Optional[PseudoLabelConfig] = None,
                  targets: Optional[TargetConfig] = None, box_cz: float = 0.0,
                  box_size: Tuple[float, float, float] = MEAN_PERSON_BOX, indices: Optional[Iterable[int]] = None,
                  jrdb_laser_z: float = -0.5) -> Dict[str, Any]:
    """Label every sample (or ``indices``) -> ``{labels, pseudo_labels, stats}`` (see module docstring)."""
    targets = targets or TargetConfig()
    labels: Dict[str, list] = {}
    pseudo: Dict[str, dict] = {}
    pred_all, true_all = [], []
    n_boxes = n_kept = n_labels = 0
    distances, ann_distances = [], []
    for i in (range(len(dataset)) if indices is None else indices):
        sample = dataset[i]
        meta = sample.get("meta", {})
        fl = label_sample(sample, source, cfg, targets, jrdb_laser_z)
        key = frame_key(meta, i)
        xy = scan_to_xy(torch.as_tensor(np.asarray(sample["scans"], dtype=np.float32)[-1]),
                        torch.as_tensor(np.asarray(sample["scan_angles"], dtype=np.float32)))
        support = [int(v) for v in ((torch.cdist(torch.as_tensor(fl.centers), xy) < targets.pos_radius).sum(1)
                                    if len(fl.centers) else [])]
        out_xy = laser_to_output_frame(fl.centers.astype(np.float64), meta)
        labels[key] = [dict(label_id=f"pedestrian:{k}", box=dict(cx=float(x), cy=float(y), cz=float(box_cz),
                                                                  l=box_size[0], w=box_size[1], h=box_size[2], rot_z=0.0),
                            attributes=dict(num_points=support[k], source=f"pseudo_{source}"))
                       for k, (x, y) in enumerate(out_xy)]
        pseudo[key] = dict(centers=fl.centers.round(4).tolist(), background=np.flatnonzero(fl.background).tolist())
        n_boxes, n_kept, n_labels = n_boxes + fl.num_boxes, n_kept + fl.num_kept_boxes, n_labels + len(fl.centers)
        distances += np.hypot(fl.centers[:, 0], fl.centers[:, 1]).tolist()
        if "gt_centers" in sample:
            ann_distances += annotation_distances_in_view(sample, xy, jrdb_laser_z).tolist()
            pred_all.append(fl.cls)
            true_all.append(true_point_classes(sample, targets.pos_radius))
    stats: Dict[str, Any] = dict(frames=len(pseudo), image_boxes=n_boxes, kept_boxes=n_kept, pseudo_labels=n_labels,
                                 source=source, label_distances=distances)
    if ann_distances:
        stats["annotation_distances"] = ann_distances
    if pred_all:
        pred, true = torch.as_tensor(np.concatenate(pred_all)), torch.as_tensor(np.concatenate(true_all))
        stats["TPR"], stats["TNR"] = label_rates(pred, true)
        stats["labelled_positive_beams"] = int((pred == 1).sum())
        stats["labelled_negative_beams"] = int((pred == 0).sum())
    return dict(labels=labels, pseudo_labels=pseudo, stats=stats)


def summary_stats(stats: Dict[str, Any]) -> Dict[str, Any]:
    """``stats`` of :func:`label_dataset` without the per-label distance lists (for files and printing)."""
    return {k: v for k, v in stats.items() if not k.endswith("_distances")}


def write_labels(result: Dict[str, Any], out_dir: str, name: str) -> str:
    """Write ``result`` (from :func:`label_dataset`) to ``out_dir/<name>.json``; returns the path."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"{name}.json")
    stats = summary_stats(result["stats"])
    with open(path, "w") as f:
        strict_json.dump(dict(labels=result["labels"], pseudo_labels=result["pseudo_labels"], stats=stats), f)
    return path
