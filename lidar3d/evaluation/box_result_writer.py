"""3D box detections of one sample as strict JSON (worlds without an official results format).

``{"boxes_3d": [[x, y, z, dx, dy, dz, yaw(, vx, vy)], ...], "scores_3d": [...], "labels_3d": [...],
"class_names": [...]}``: boxes in the sample's LiDAR / base frame (metres, radians, gravity centre),
labels indexing ``class_names``. A non-finite box or score is an error (JSON has no NaN or Infinity).
"""
from __future__ import annotations

import json
import os
from typing import Dict, Sequence

import numpy as np

from ..datasets.io.errors import DataFormatError, require_file
from ..utils import strict_json

KEYS = ("boxes_3d", "scores_3d", "labels_3d", "class_names")


def write_box_results(path: str, boxes, scores, labels, class_names: Sequence[str]) -> str:
    """Write one sample's boxes ``[K, 7+]``, scores ``[K]`` and labels ``[K]``; returns ``path``."""
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    boxes = np.asarray(boxes, dtype=np.float64)
    boxes = boxes.reshape(len(scores), -1) if boxes.size else np.zeros((len(scores), 7))
    if len(labels) != len(scores) or (len(boxes) and boxes.shape[1] < 7):
        raise ValueError(f"{path}: boxes {boxes.shape}, scores {scores.shape} and labels {labels.shape} do not fit "
                         f"(need [K, 7+], [K], [K])")
    if not (np.isfinite(boxes).all() and np.isfinite(scores).all()):
        raise ValueError(f"{path}: NaN/inf in boxes or scores")
    if len(labels) and (labels.min() < 0 or labels.max() >= len(class_names)):
        raise ValueError(f"{path}: label {int(labels.max() if labels.min() >= 0 else labels.min())} does not index "
                         f"class_names {list(class_names)}")
    doc = dict(boxes_3d=boxes.tolist(), scores_3d=scores.tolist(), labels_3d=labels.tolist(),
               class_names=[str(c) for c in class_names])
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        strict_json.dump(doc, f)
    return path


def _reject_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def read_box_results(path) -> Dict:
    """``boxes_3d float64 [K, 7+]``, ``scores_3d [K]``, ``labels_3d int64 [K]``, ``class_names`` of one file."""
    require_file(path)
    with open(path) as f:
        try:
            doc = json.load(f, parse_constant=_reject_constant)
        except ValueError as err:
            raise DataFormatError(path, f"not strict JSON ({err})") from None
    missing = [k for k in KEYS if k not in doc]
    if missing:
        raise DataFormatError(path, f"missing keys {missing} (has {sorted(doc)})")
    scores = np.asarray(doc["scores_3d"], dtype=np.float64).reshape(-1)
    boxes = np.asarray(doc["boxes_3d"], dtype=np.float64)
    boxes = boxes.reshape(len(scores), -1) if boxes.size else np.zeros((len(scores), 7))
    labels = np.asarray(doc["labels_3d"], dtype=np.int64).reshape(-1)
    if len(labels) != len(scores) or len(boxes) != len(scores):
        raise DataFormatError(path, f"{len(boxes)} boxes, {len(scores)} scores and {len(labels)} labels")
    return dict(boxes_3d=boxes, scores_3d=scores, labels_3d=labels, class_names=list(doc["class_names"]))
