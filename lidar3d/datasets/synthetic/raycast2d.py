"""Exact planar ray casting: rays from one origin against circles and line segments (numpy, vectorised).

Used by every synthetic world that has a 2D laser: legs, table legs, pillars and poles are circles;
walls, doors and furniture sides are segments. All lengths are metres, angles radians (CCW from +x).
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

_EPS = 1e-9


def ray_circle_distances(origin: np.ndarray, dirs: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Distance along each ray to the first crossing of each circle.

    origin [2]; dirs [P, 2] unit vectors; circles [C, 3] as (cx, cy, radius).
    Returns [P, C], ``inf`` where the ray misses. A ray starting inside a circle sees its far side
    (the exit point), which is what a sensor inside a ring-shaped object would measure.
    """
    oc = circles[:, :2] - origin[None, :]                       # [C, 2]
    b = dirs @ oc.T                                             # [P, C] projection of centre on ray
    c = (oc * oc).sum(1) - circles[:, 2] ** 2                   # [C]   |oc|^2 - r^2
    disc = b * b - c[None, :]
    sq = np.sqrt(np.maximum(disc, 0.0))
    t = np.where(c[None, :] > 0, b - sq, b + sq)                # entry point, or exit from inside
    ok = (disc >= 0) & (t > _EPS)
    return np.where(ok, t, np.inf)


def ray_segment_distances(origin: np.ndarray, dirs: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance along each ray to each segment.

    origin [2]; dirs [P, 2] unit vectors; segments [S, 4] as (x1, y1, x2, y2).
    Returns [P, S], ``inf`` where the ray misses or runs parallel to the segment.
    """
    a = segments[:, :2] - origin[None, :]                       # [S, 2] segment start rel. origin
    s = segments[:, 2:] - segments[:, :2]                       # [S, 2] segment direction
    denom = dirs[:, :1] * s[None, :, 1] - dirs[:, 1:] * s[None, :, 0]          # cross(d, s) [P, S]
    t_num = a[:, 0] * s[:, 1] - a[:, 1] * s[:, 0]                               # cross(a, s) [S]
    u_num = a[None, :, 0] * dirs[:, 1:] - a[None, :, 1] * dirs[:, :1]           # cross(a, d) [P, S]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = t_num[None, :] / denom
        u = u_num / denom
    ok = (np.abs(denom) > _EPS) & (t > _EPS) & (u >= 0.0) & (u <= 1.0)
    return np.where(ok, t, np.inf)


def cast_rays_2d(origin: np.ndarray, angles: np.ndarray, circles: Optional[np.ndarray] = None,
                 segments: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray]:
    """First hit of every ray.

    origin [2] (x, y); angles [P] world-frame ray directions; circles [C, 3]; segments [S, 4].
    Returns ``ranges [P]`` (``inf`` where nothing is hit) and ``hit [P]`` int64: -1 for no hit,
    ``0..C-1`` for circle ``i``, ``C..C+S-1`` for segment ``i - C``.
    """
    origin = np.asarray(origin, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    parts = []
    if circles is not None and len(circles):
        parts.append(ray_circle_distances(origin, dirs, np.asarray(circles, dtype=np.float64)))
    if segments is not None and len(segments):
        parts.append(ray_segment_distances(origin, dirs, np.asarray(segments, dtype=np.float64)))
    if not parts:
        return np.full(len(angles), np.inf), np.full(len(angles), -1, dtype=np.int64)
    dist = np.concatenate(parts, axis=1) if len(parts) > 1 else parts[0]
    hit = dist.argmin(axis=1)
    ranges = dist[np.arange(len(angles)), hit]
    hit = np.where(np.isfinite(ranges), hit, -1).astype(np.int64)
    return ranges, hit


def rectangle_segments(center: np.ndarray, size: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """The four sides of oriented rectangles: center [R, 2], size [R, 2] (length, width), yaw [R].

    Returns segments [4R, 4]. Used for cabinets, boxes and car footprints.
    """
    center = np.asarray(center, dtype=np.float64).reshape(-1, 2)
    size = np.asarray(size, dtype=np.float64).reshape(-1, 2)
    yaw = np.asarray(yaw, dtype=np.float64).reshape(-1)
    corners_local = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])     # [4, 2]
    local = corners_local[None] * size[:, None, :]                                     # [R, 4, 2]
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    world = np.stack([c * local[..., 0] - s * local[..., 1], s * local[..., 0] + c * local[..., 1]], -1)
    world = world + center[:, None, :]
    nxt = np.roll(world, -1, axis=1)
    return np.concatenate([world, nxt], axis=-1).reshape(-1, 4)
