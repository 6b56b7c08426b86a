"""KITTI ``label_2`` files: parsing, writing, and camera-frame labels <-> LiDAR boxes.

A label line has 15 fields (16 with a score in result files): type, truncated, occluded, alpha,
bbox (l, t, r, b pixels), dimensions (h, w, l metres), location (bottom centre, rectified camera),
rotation_y. A LiDAR box is ``(x, y, z, dx, dy, dz, yaw)`` with the gravity centre, ``dx = l``,
``dy = w``, ``dz = h`` and ``yaw = -rotation_y - pi/2`` (camera y is taken as exactly -z of the
LiDAR for heights and yaw, as KITTI's own devkit does), so the round trip is exact.
"""
from __future__ import annotations

from typing import Dict, List, Optional

import numpy as np

from .io.errors import DataFormatError, require_file
from .kitti_calib import camera_to_lidar, lidar_to_camera

KITTI_TYPES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc", "DontCare")


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def empty_annos() -> Dict[str, np.ndarray]:
    """Annotation dict with no object (the shapes :func:`read_kitti_label` returns)."""
    return dict(name=np.zeros(0, dtype="<U16"), truncated=np.zeros(0), occluded=np.zeros(0, dtype=np.int64),
                alpha=np.zeros(0), bbox=np.zeros((0, 4)), dimensions=np.zeros((0, 3)),
                location=np.zeros((0, 3)), rotation_y=np.zeros(0), score=np.zeros(0))


def parse_kitti_lines(lines: List[str], path="<label>", with_score: Optional[bool] = None) -> Dict[str, np.ndarray]:
    """Parse label lines into arrays: ``name [M]``, ``truncated``, ``occluded``, ``alpha``, ``bbox [M, 4]``,
    ``dimensions [M, 3]`` (h, w, l, as in the file), ``location [M, 3]``, ``rotation_y``, ``score``.

    A line with the wrong number of fields, a non-number or an unknown type raises
    :class:`DataFormatError` naming ``path`` and the 1-based line.
    """
    rows, names = [], []
    for no, line in enumerate(lines, start=1):
        tok = line.split()
        if not tok:
            continue
        if len(tok) not in (15, 16) or (with_score is True and len(tok) != 16):
            raise DataFormatError(path, f"expected 15 fields (16 with score), got {len(tok)}", line=no)
        if tok[0] not in KITTI_TYPES:
            raise DataFormatError(path, f"unknown object type {tok[0]!r} (known: {', '.join(KITTI_TYPES)})", line=no)
        try:
            vals = [float(v) for v in tok[1:]]
        except ValueError:
            raise DataFormatError(path, f"non-numeric field in {line.strip()!r}", line=no) from None
        if not np.all(np.isfinite(vals)):
            raise DataFormatError(path, "NaN/inf in label fields", line=no)
        if len(vals) == 14:
            vals.append(np.nan)
        names.append(tok[0])
        rows.append(vals)
    if not rows:
        return empty_annos()
    a = np.asarray(rows, dtype=np.float64)
    return dict(name=np.asarray(names, dtype="<U16"), truncated=a[:, 0], occluded=a[:, 1].astype(np.int64),
                alpha=a[:, 2], bbox=a[:, 3:7], dimensions=a[:, 7:10], location=a[:, 10:13],
                rotation_y=a[:, 13], score=a[:, 14])


def read_kitti_label(path) -> Dict[str, np.ndarray]:
    """Read one ``label_2/*.txt`` (or result) file; see :func:`parse_kitti_lines`."""
    require_file(path)
    with open(path) as f:
        return parse_kitti_lines(f.read().splitlines(), path=path)


def camera_boxes_to_lidar(dimensions: np.ndarray, location: np.ndarray, rotation_y: np.ndarray,
                          calib: Dict[str, np.ndarray]) -> np.ndarray:
    """KITTI camera labels -> LiDAR boxes ``float64 [M, 7]`` (gravity centre, dx=l, dy=w, dz=h, yaw)."""
    h, w, l = dimensions[:, 0], dimensions[:, 1], dimensions[:, 2]
    bottom = camera_to_lidar(location, calib)
    centre = bottom + np.stack([np.zeros_like(h), np.zeros_like(h), h / 2], axis=1)
    yaw = _wrap(-rotation_y - np.pi / 2)
    return np.concatenate([centre, np.stack([l, w, h, yaw], axis=1)], axis=1)


def lidar_boxes_to_camera(boxes: np.ndarray, calib: Dict[str, np.ndarray]):
    """Inverse of :func:`camera_boxes_to_lidar`: ``(dimensions [M, 3] hwl, location [M, 3], rotation_y [M])``."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, boxes.shape[-1] if np.ndim(boxes) > 1 else 7)
    l, w, h, yaw = boxes[:, 3], boxes[:, 4], boxes[:, 5], boxes[:, 6]
    bottom = boxes[:, :3] - np.stack([np.zeros_like(h), np.zeros_like(h), h / 2], axis=1)
    location = lidar_to_camera(bottom, calib)
    rotation_y = _wrap(-yaw - np.pi / 2)
    return np.stack([h, w, l], axis=1), location, rotation_y


def camera_box_corners(dimensions: np.ndarray, location: np.ndarray, rotation_y: np.ndarray) -> np.ndarray:
    """8 corners ``[M, 8, 3]`` of camera-frame boxes (bottom face first), for 2D box projection."""
    h, w, l = dimensions[:, 0:1], dimensions[:, 1:2], dimensions[:, 2:3]
    xs = np.concatenate([l, l, -l, -l, l, l, -l, -l], axis=1) / 2
    ys = np.concatenate([0 * h, 0 * h, 0 * h, 0 * h, -h, -h, -h, -h], axis=1)
    zs = np.concatenate([w, -w, -w, w, w, -w, -w, w], axis=1) / 2
    c, s = np.cos(rotation_y)[:, None], np.sin(rotation_y)[:, None]
    x = c * xs + s * zs
    z = -s * xs + c * zs
    return np.stack([x, ys, z], axis=2) + location[:, None, :]


def observation_angle(location: np.ndarray, rotation_y: np.ndarray) -> np.ndarray:
    """KITTI ``alpha``: yaw relative to the ray from the camera to the object, in [-pi, pi)."""
    return _wrap(rotation_y - np.arctan2(location[:, 0], location[:, 2]))


def format_kitti_line(name: str, truncated: float, occluded: int, alpha: float, bbox, dimensions, location,
                      rotation_y: float, score: Optional[float] = None) -> str:
    """One label line, 2 decimals as KITTI writes them (plus a 4-decimal score for result files)."""
    parts = [name, f"{truncated:.2f}", f"{int(occluded)}", f"{alpha:.2f}"]
    parts += [f"{v:.2f}" for v in bbox] + [f"{v:.2f}" for v in dimensions] + [f"{v:.2f}" for v in location]
    parts.append(f"{rotation_y:.2f}")
    if score is not None:
        parts.append(f"{score:.4f}")
    return " ".join(parts)
