"""JRDB sensor geometry: upper/lower Velodyne and 2D laser to the base frame, stitched-image projection.

All frames are x forward, y left, z up (metres). Two calibrations are offered:

* ``'dr_spaam'``: the constants of the DR-SPAAM code: upper lidar yaw +0.085 rad, z +0.33529 m; lower
  lidar z -0.13511 m; 2D laser yaw +pi/120.
* ``'lidars_yaml'``: ``calibration/lidars.yaml`` of the JRDB toolkit: ``upper2ego`` and
  ``lower2upper`` 4x4 matrices (the lower lidar then sits ~1.6 mm / 0.3 deg from the constants above).
"""
from __future__ import annotations

import os
from typing import Dict

import numpy as np

from .io.errors import DataFormatError, require_file
import yaml

LASER_YAW = np.pi / 120.0
LASER_BEAMS = 1091
STITCHED_WIDTH, STITCHED_HEIGHT = 3760, 480


def rigid_z(yaw: float, translation) -> np.ndarray:
    """4x4 transform: rotation ``yaw`` about +z, then ``translation``."""
    c, s = np.cos(yaw), np.sin(yaw)
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:3, 3] = translation
    return m


def dr_spaam_calibration() -> Dict[str, np.ndarray]:
    return dict(upper2base=rigid_z(0.085, (0, 0, 0.33529)), lower2base=rigid_z(0.0, (0, 0, -0.13511)),
                laser2base=rigid_z(LASER_YAW, (0, 0, 0)))


def read_lidars_yaml(path) -> Dict[str, np.ndarray]:
    """``upper2base`` and ``lower2base`` (= upper2ego @ lower2upper) from the toolkit's ``lidars.yaml``."""

    require_file(path)
    with open(path) as f:
        text = "".join(ln for ln in f if not ln.startswith("%YAML"))   # PyYAML reads YAML 1.1 only
    try:
        doc = yaml.safe_load(text)
        upper = np.asarray(doc["lidar"]["upper2ego"], dtype=np.float64)
        lower2upper = np.asarray(doc["lidar"]["lower2upper"], dtype=np.float64)
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as err:
        raise DataFormatError(path, f"needs lidar.upper2ego and lidar.lower2upper 4x4 matrices ({err})") from None
    if upper.shape != (4, 4) or lower2upper.shape != (4, 4):
        raise DataFormatError(path, "lidar.upper2ego / lower2upper must be 4x4")
    return dict(upper2base=upper, lower2base=upper @ lower2upper, laser2base=rigid_z(LASER_YAW, (0, 0, 0)))


def load_calibration(kind: str, root: str) -> Dict[str, np.ndarray]:
    if kind == "dr_spaam":
        return dr_spaam_calibration()
    if kind == "lidars_yaml":
        return read_lidars_yaml(os.path.join(root, "calibration", "lidars.yaml"))
    raise ValueError(f"JRDB calibration must be 'dr_spaam' or 'lidars_yaml', got {kind!r}")


def transform_points(points: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = points.copy()
    out[:, :3] = (points[:, :3].astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(points.dtype)
    return out


def laser_angles(num_beams: int = LASER_BEAMS) -> np.ndarray:
    """Beam angles of the merged JRDB laser: ``linspace(-pi, pi, 1091)`` (both ends, straight back)."""
    return np.linspace(-np.pi, np.pi, num_beams).astype(np.float32)


def laser_to_base_xy(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """One scan ``[P]`` -> base-frame xy ``[P, 2]`` (the laser is yawed by pi/120)."""
    phi = angles + LASER_YAW
    return np.stack([ranges * np.cos(phi), ranges * np.sin(phi)], axis=1)


def project_to_stitched(points: np.ndarray):
    """Base-frame points ``[N, 3]`` -> stitched-panorama pixels ``(u [N], v [N], visible [N])``.

    Cylindrical model of the DR-SPAAM code: theta = atan2(-y, x), u = W (theta / 2pi + 0.5),
    v = 485.78 (-z / x) cos(theta) + 0.4375 H, which equals 485.78 (-z / hypot(x, y)) + 0.4375 H and
    is written that way (defined behind the robot too). Every column exists; visible means ``0 <= v < H``.
    """
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    theta = np.arctan2(-y, x)
    u = STITCHED_WIDTH * (theta / (2 * np.pi) + 0.5)
    depth = np.hypot(x, y)
    v = 485.78 * (-z / np.maximum(depth, 1e-6)) + 0.4375 * STITCHED_HEIGHT
    return u, v, (depth > 1e-6) & (v >= 0) & (v < STITCHED_HEIGHT)
