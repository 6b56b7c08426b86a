"""Uniform random points on rectangles and on the outer faces of axis-aligned boxes (numpy).

A face is ``origin [3] + a * u [3] + b * v [3]`` for a, b in [0, 1]; a box contributes its four sides
and its top (the bottom rests on the floor and is never seen by a scanner).
"""
from __future__ import annotations

from typing import Tuple

import numpy as np


def box_faces(boxes: np.ndarray, bottom: bool = False) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Faces of axis-aligned boxes [B, 6] (cx, cy, cz, sx, sy, sz).

    Returns origin [F, 3], u [F, 3], v [F, 3] and owner [F] (box index); F = 5B (6B with bottom).
    """
    c, s = boxes[:, :3], boxes[:, 3:6]
    lo = c - s / 2
    ex, ey, ez = (np.eye(3)[None] * s[:, None, :]).transpose(1, 0, 2)  # [B, 3] edge vectors along x, y, z
    faces = [(lo, ey, ez), (lo + ex, ey, ez),          # -x, +x
             (lo, ex, ez), (lo + ey, ex, ez),          # -y, +y
             (lo + ez, ex, ey)]                        # top
    if bottom:
        faces.append((lo, ex, ey))
    origin = np.concatenate([f[0] for f in faces])
    u = np.concatenate([f[1] for f in faces])
    v = np.concatenate([f[2] for f in faces])
    owner = np.tile(np.arange(len(boxes)), len(faces))
    return origin, u, v, owner


def sample_faces(rng: np.random.Generator, origin: np.ndarray, u: np.ndarray, v: np.ndarray,
                 density: float) -> Tuple[np.ndarray, np.ndarray]:
    """About ``density`` points per m^2 on every face (Poisson counts): points [N, 3], face index [N]."""
    area = np.linalg.norm(np.cross(u, v), axis=1)
    counts = rng.poisson(area * density)
    face = np.repeat(np.arange(len(area)), counts)
    ab = rng.random((len(face), 2))
    pts = origin[face] + ab[:, :1] * u[face] + ab[:, 1:] * v[face]
    return pts, face


def points_in_aabbs(points: np.ndarray, boxes: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """bool [N, B]: point inside axis-aligned box (cx, cy, cz, sx, sy, sz) enlarged by ``margin``."""
    half = boxes[None, :, 3:6] / 2 + margin
    return (np.abs(points[:, None, :3] - boxes[None, :, :3]) <= half).all(-1)
