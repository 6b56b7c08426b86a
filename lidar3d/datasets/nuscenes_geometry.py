"""nuScenes geometry: quaternions (w, x, y, z), rigid transforms, and global <-> LiDAR boxes.

nuScenes stores poses as ``translation [3]`` + ``rotation`` quaternion ``[w, x, y, z]`` and boxes in the
global frame as centre, size ``(w, l, h)`` and a quaternion. Our boxes are LiDAR-frame
``(x, y, z, dx=l, dy=w, dz=h, yaw)`` (+ ``vx, vy``).
"""
from __future__ import annotations

from typing import Tuple

import numpy as np


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrix ``[..., 3, 3]`` of unit quaternions ``[..., 4]`` (w, x, y, z)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Quaternions ``[..., 4]`` (w, x, y, z, with w >= 0) of rotation matrices ``[..., 3, 3]``."""
    m = np.asarray(m, dtype=np.float64)
    tr = np.trace(m, axis1=-2, axis2=-1)
    # the four standard branches, evaluated for all and picked by the largest pivot (stable)
    cands = np.stack([
        np.stack([1 + tr, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1),
        np.stack([m[..., 2, 1] - m[..., 1, 2], 1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                  m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
        np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                  1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], m[..., 1, 2] + m[..., 2, 1]], -1),
        np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1],
                  1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]], -1)], -2)      # [..., 4, 4]
    pivots = np.stack([1 + tr, 1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                       1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], 1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]], -1)
    best = np.argmax(pivots, axis=-1)
    q = np.take_along_axis(cands, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def pose_matrix(translation, rotation) -> np.ndarray:
    """4x4 homogeneous transform of a nuScenes pose record (child frame -> parent frame)."""
    t = np.eye(4)
    t[:3, :3] = quaternion_to_matrix(rotation)
    t[:3, 3] = translation
    return t


def yaw_rotation(yaw: np.ndarray) -> np.ndarray:
    """Rotations ``[K, 3, 3]`` about +z by ``yaw [K]``."""
    c, s = np.cos(yaw), np.sin(yaw)
    z, o = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def global_boxes_to_lidar(translation: np.ndarray, size: np.ndarray, rotation: np.ndarray, velocity: np.ndarray,
                          global2lidar: np.ndarray) -> np.ndarray:
    """Global boxes (``[M, 3]`` centre, ``[M, 3]`` w-l-h, ``[M, 4]`` quaternion, ``[M, 2]`` velocity)
    -> LiDAR boxes ``[M, 9]`` (x, y, z, dx, dy, dz, yaw, vx, vy)."""
    r, t = global2lidar[:3, :3], global2lidar[:3, 3]
    centre = translation @ r.T + t
    rot = r[None] @ quaternion_to_matrix(rotation)
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    vel3 = np.concatenate([velocity, np.zeros((len(velocity), 1))], axis=1) @ r.T
    return np.concatenate([centre, size[:, [1, 0, 2]], yaw[:, None], vel3[:, :2]], axis=1)


def lidar_boxes_to_global(boxes: np.ndarray, lidar2global: np.ndarray) -> Tuple[np.ndarray, ...]:
    """Inverse of :func:`global_boxes_to_lidar`: ``(translation, size w-l-h, quaternion, velocity [M, 2])``.

    Boxes with only 7 columns get zero velocity.
    """
    r, t = lidar2global[:3, :3], lidar2global[:3, 3]
    translation = boxes[:, :3] @ r.T + t
    size = boxes[:, [4, 3, 5]]
    quat = matrix_to_quaternion(r[None] @ yaw_rotation(boxes[:, 6]))
    vel = boxes[:, 7:9] if boxes.shape[1] >= 9 else np.zeros((len(boxes), 2))
    vel3 = np.concatenate([vel, np.zeros((len(boxes), 1))], axis=1) @ r.T
    return translation, size, quat, vel3[:, :2]
