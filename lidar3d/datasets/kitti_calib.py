"""KITTI calibration (``calib/*.txt``): matrices, LiDAR <-> rectified camera, image projection.

Frames: LiDAR (x forward, y left, z up); rectified camera 0 (x right, y down, z forward). A LiDAR point
maps to the rectified camera by ``R0_rect @ Tr_velo_to_cam``, and to image_2 pixels by ``P2`` after that.
"""
from __future__ import annotations

from typing import Dict

import numpy as np

from .io.errors import DataFormatError, require_file

_SHAPES = {"P0": (3, 4), "P1": (3, 4), "P2": (3, 4), "P3": (3, 4), "R0_rect": (3, 3),
           "Tr_velo_to_cam": (3, 4), "Tr_imu_to_velo": (3, 4)}
_REQUIRED = ("P2", "R0_rect", "Tr_velo_to_cam")


def read_kitti_calib(path) -> Dict[str, np.ndarray]:
    """Parse a calib file into float64 matrices keyed by name (``P0..P3, R0_rect, Tr_velo_to_cam, ...``).

    Also adds the derived 4x4 matrices of :func:`complete_calib`. A line that is not ``KEY: numbers``,
    a matrix with the wrong number of values, or a missing P2 / R0_rect / Tr_velo_to_cam raises
    :class:`DataFormatError` naming the file (and line).
    """
    require_file(path)
    calib: Dict[str, np.ndarray] = {}
    with open(path) as f:
        for no, line in enumerate(f, start=1):
            if not line.strip():
                continue
            if ":" not in line:
                raise DataFormatError(path, f"expected 'KEY: values', got {line.strip()!r}", line=no)
            key, values = line.split(":", 1)
            key = key.strip()
            try:
                nums = np.array([float(v) for v in values.split()], dtype=np.float64)
            except ValueError:
                raise DataFormatError(path, f"non-numeric value in {key}", line=no) from None
            shape = _SHAPES.get(key)
            if shape is not None:
                if nums.size != shape[0] * shape[1]:
                    raise DataFormatError(path, f"{key} has {nums.size} values, expected {shape[0] * shape[1]}", line=no)
                nums = nums.reshape(shape)
            calib[key] = nums
    missing = [k for k in _REQUIRED if k not in calib]
    if missing:
        raise DataFormatError(path, f"missing calibration matrices {missing}")
    return complete_calib(calib)


def complete_calib(calib: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """Add the derived 4x4 matrices: ``R0_rect_4x4``, ``Tr_velo_to_cam_4x4``, ``lidar2cam`` (their product)
    and ``lidar2img`` (``P2 @ lidar2cam``; rows 0-2 are the 3x4 projection, row 3 is [0, 0, 0, 1])."""
    calib = {k: np.asarray(v, dtype=np.float64) for k, v in calib.items()}
    r0 = np.eye(4)
    r0[:3, :3] = calib["R0_rect"]
    tr = np.eye(4)
    tr[:3, :4] = calib["Tr_velo_to_cam"]
    p2 = np.eye(4)
    p2[:3, :4] = calib["P2"]
    calib["R0_rect_4x4"] = r0
    calib["Tr_velo_to_cam_4x4"] = tr
    calib["lidar2cam"] = r0 @ tr
    calib["lidar2img"] = p2 @ calib["lidar2cam"]
    return calib


def lidar_to_camera(points: np.ndarray, calib: Dict[str, np.ndarray]) -> np.ndarray:
    """LiDAR ``[N, 3]`` -> rectified camera ``[N, 3]`` (metres)."""
    m = calib["lidar2cam"]
    return points[:, :3] @ m[:3, :3].T + m[:3, 3]


def camera_to_lidar(points: np.ndarray, calib: Dict[str, np.ndarray]) -> np.ndarray:
    """Rectified camera ``[N, 3]`` -> LiDAR ``[N, 3]`` (exact inverse of :func:`lidar_to_camera`)."""
    inv = np.linalg.inv(calib["lidar2cam"])
    return points[:, :3] @ inv[:3, :3].T + inv[:3, 3]


def project_camera_to_image(points_cam: np.ndarray, calib: Dict[str, np.ndarray]) -> np.ndarray:
    """Rectified camera ``[N, 3]`` -> image_2 pixels ``[N, 2]`` (u right, v down); depth is ``points_cam[:, 2]``."""
    p2 = calib["P2"]
    hom = points_cam @ p2[:, :3].T + p2[:, 3]
    depth = np.where(np.abs(hom[:, 2:3]) < 1e-9, 1e-9, hom[:, 2:3])
    return hom[:, :2] / depth


def frustum_mask(points: np.ndarray, calib: Dict[str, np.ndarray], image_shape) -> np.ndarray:
    """Bool ``[N]``: LiDAR points in front of camera 2 that project inside an ``(H, W)`` image."""
    cam = lidar_to_camera(points, calib)
    uv = project_camera_to_image(cam, calib)
    h, w = image_shape
    return (cam[:, 2] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)


def png_size(path):
    """``(height, width)`` of a PNG from its IHDR chunk (no image library needed)."""
    require_file(path)
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise DataFormatError(path, "not a PNG file")
    width = int.from_bytes(head[16:20], "big")
    height = int.from_bytes(head[20:24], "big")
    return height, width
