"""JRDB annotation and timestamp files (formats in ``../shared/data/jrdb/FORMAT.md``).

* ``labels/labels_3d/<seq>.json``: ``{"labels": {"000123.pcd": [{label_id, box: {cx, cy, cz, l, w, h,
  rot_z}, attributes: {num_points, ...}}, ...]}}``; boxes are already ours (centre, l/w/h along the
  box axes, yaw about +z) in the base frame.
* ``labels/labels_2d_stitched/<seq>.json`` and ``detections/detections_2d_stitched/<seq>.json``:
  ``[x0, y0, w, h]`` boxes on the stitched image per ``"000123.jpg"``.
* ``timestamps/<seq>/frames_pc.json`` / ``frames_img.json``: ``{"data": [{frame_id, timestamp, ...}]}``;
  ``lasers/<seq>/timestamps.txt``: one line of laser message times.
"""
from __future__ import annotations

import json
from typing import Dict, List

import numpy as np

from .io.errors import DataFormatError, require_file


def read_json(path):
    require_file(path)
    try:
        with open(path) as f:
            return json.load(f)
    except json.JSONDecodeError as err:
        raise DataFormatError(path, f"invalid JSON: {err.msg}", line=err.lineno) from None


def parse_boxes_3d(objects: List[dict], path, frame: str, person_only: bool = True) -> Dict[str, np.ndarray]:
    """``boxes [M, 7]``, ``num_points [M]``, ``label_ids [M]`` of one frame's 3D labels."""
    boxes, npts, ids = [], [], []
    for k, obj in enumerate(objects):
        lid = str(obj.get("label_id", ""))
        if person_only and not lid.startswith("pedestrian:"):
            continue
        try:
            b = obj["box"]
            box = [float(b[key]) for key in ("cx", "cy", "cz", "l", "w", "h", "rot_z")]
        except (KeyError, TypeError, ValueError):
            raise DataFormatError(path, f"frame {frame} object {k} ({lid}): box needs numeric cx, cy, cz, l, w, h, rot_z") from None
        if not np.all(np.isfinite(box)):
            raise DataFormatError(path, f"frame {frame} object {k} ({lid}): NaN/inf in box")
        boxes.append(box)
        npts.append(int(obj.get("attributes", {}).get("num_points", -1)))
        ids.append(lid)
    out = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    out[:, 6] = (out[:, 6] + np.pi) % (2 * np.pi) - np.pi
    return dict(boxes=out, num_points=np.asarray(npts, dtype=np.int64), label_ids=np.asarray(ids, dtype=str))


def parse_boxes_2d(objects: List[dict], path, frame: str, person_only: bool = True) -> Dict[str, np.ndarray]:
    """``boxes [K, 4]`` as (x0, y0, x1, y1) pixels, ``scores [K]`` (1 for labels), ``label_ids [K]``."""
    boxes, scores, ids = [], [], []
    for k, obj in enumerate(objects):
        lid = str(obj.get("label_id", ""))
        if person_only and not (lid.startswith("pedestrian:") or lid.startswith("person:")):
            continue
        try:
            x0, y0, w, h = (float(v) for v in obj["box"])
        except (KeyError, TypeError, ValueError):
            raise DataFormatError(path, f"frame {frame} object {k}: box must be [x0, y0, w, h]") from None
        boxes.append([x0, y0, x0 + w, y0 + h])
        scores.append(float(obj.get("score", 1.0)))
        ids.append(lid)
    return dict(boxes=np.asarray(boxes, dtype=np.float32).reshape(-1, 4), scores=np.asarray(scores, dtype=np.float32),
                label_ids=np.asarray(ids, dtype=str))


def read_frame_times(path) -> Dict[int, float]:
    """``{frame_id: timestamp}`` from a ``frames_pc.json`` / ``frames_img.json``."""
    doc = read_json(path)
    try:
        return {int(f["frame_id"]): float(f["timestamp"]) for f in doc["data"]}
    except (KeyError, TypeError, ValueError):
        raise DataFormatError(path, "expected {'data': [{frame_id, timestamp, ...}]}") from None


def read_laser_times(path) -> np.ndarray:
    require_file(path)
    try:
        return np.loadtxt(path, dtype=np.float64, ndmin=1)
    except ValueError as err:
        raise DataFormatError(path, f"laser timestamps are not numbers ({err})") from None


def nearest(times: np.ndarray, query: float) -> int:
    """Index of the time closest to ``query`` (``times`` sorted)."""
    i = int(np.searchsorted(times, query))
    if i == 0:
        return 0
    if i >= len(times):
        return len(times) - 1
    return i if times[i] - query < query - times[i - 1] else i - 1
