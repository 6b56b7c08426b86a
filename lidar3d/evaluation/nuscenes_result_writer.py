"""nuScenes detection results JSON (the official submission format) from LiDAR-frame predictions.

``{"meta": {use_camera, use_lidar, use_radar, use_map, use_external}, "results": {sample_token: [box]}}``
with each box ``{sample_token, translation, size (w, l, h), rotation (w, x, y, z), velocity (vx, vy),
detection_name, detection_score, attribute_name}`` in the global frame.
"""
from __future__ import annotations

import json
from typing import Dict, List, Sequence

import numpy as np

from ..datasets.nuscenes_geometry import lidar_boxes_to_global
from ..utils import strict_json
from ..datasets.io.errors import DataFormatError, require_file

# attribute given to a class when the detector predicts none (moving vs static from the speed)
_MOVING, _STATIC = 0.2, {"car": "vehicle.parked", "truck": "vehicle.parked", "bus": "vehicle.stopped",
                         "trailer": "vehicle.parked", "construction_vehicle": "vehicle.parked",
                         "motorcycle": "cycle.without_rider", "bicycle": "cycle.without_rider",
                         "pedestrian": "pedestrian.standing", "barrier": "", "traffic_cone": ""}
_MOVING_ATTR = {"car": "vehicle.moving", "truck": "vehicle.moving", "bus": "vehicle.moving",
                "trailer": "vehicle.moving", "construction_vehicle": "vehicle.moving",
                "motorcycle": "cycle.with_rider", "bicycle": "cycle.with_rider", "pedestrian": "pedestrian.moving",
                "barrier": "", "traffic_cone": ""}


def default_attribute(name: str, velocity: np.ndarray) -> str:
    """The attribute of a class from its speed (m/s), as the common LiDAR baselines do."""
    return _MOVING_ATTR[name] if float(np.hypot(*velocity)) > _MOVING else _STATIC[name]


def predictions_to_nuscenes_records(sample_token: str, boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray,
                                    classes: Sequence[str], lidar2global: np.ndarray) -> List[Dict]:
    """LiDAR boxes ``[K, 7 or 9]`` of one keyframe -> official result records (global frame)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(len(scores), -1) if len(scores) else np.zeros((0, 9))
    translation, size, quat, vel = lidar_boxes_to_global(boxes, np.asarray(lidar2global, dtype=np.float64))
    out = []
    for i in range(len(boxes)):
        name = classes[int(labels[i])]
        out.append(dict(sample_token=sample_token, translation=translation[i].tolist(),
                        size=np.maximum(size[i], 1e-3).tolist(), rotation=quat[i].tolist(), velocity=vel[i].tolist(),
                        detection_name=name, detection_score=float(scores[i]),
                        attribute_name=default_attribute(name, vel[i])))
    return out


def write_nuscenes_results(path: str, results: Dict[str, List[Dict]], use_lidar: bool = True,
                           use_camera: bool = False) -> str:
    """Write the results JSON; ``results`` maps every evaluated sample token to its records."""
    doc = dict(meta=dict(use_camera=use_camera, use_lidar=use_lidar, use_radar=False, use_map=False,
                         use_external=False), results=results)
    with open(path, "w") as f:
        strict_json.dump(doc, f)
    return path


RECORD_KEYS = ("sample_token", "translation", "size", "rotation", "velocity", "detection_name", "detection_score",
               "attribute_name")


def read_nuscenes_results(path) -> Dict[str, List[Dict]]:
    """``{sample_token: [record]}`` of a results JSON, checking the official top-level and record keys
    (the devkit's own ``load_prediction`` reads the same file into ``EvalBoxes``)."""

    require_file(path)
    with open(path) as f:
        try:
            doc = json.load(f)
        except ValueError as err:
            raise DataFormatError(path, f"not JSON ({err})") from None
    if not isinstance(doc, dict) or "results" not in doc or "meta" not in doc:
        raise DataFormatError(path, "expected {'meta': {...}, 'results': {sample_token: [box, ...]}}")
    for token, records in doc["results"].items():
        for i, rec in enumerate(records):
            missing = [k for k in RECORD_KEYS if k not in rec]
            if missing or rec["sample_token"] != token:
                raise DataFormatError(path, f"results[{token!r}][{i}]: missing keys {missing}" if missing else
                                      f"results[{token!r}][{i}] has sample_token {rec['sample_token']!r}")
    return doc["results"]
