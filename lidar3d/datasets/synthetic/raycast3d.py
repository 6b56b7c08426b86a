"""Exact 3D ray casting against a ground plane, oriented boxes, vertical cylinders and spheres (numpy).

Rays are tested only against primitives whose bounding sphere they can reach: for a spinning LiDAR the
rays form a (beam row x azimuth column) grid, so every primitive maps to a block of rows and columns
(:func:`candidate_pairs`), and intersection work is proportional to what each object covers instead of
rays x objects. Large primitives (buildings) are tested densely. Lengths in metres, angles in radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np
import torch

_EPS = 1e-9


@dataclass
class Primitives:
    """World geometry. boxes [B, 7] (x, y, z, dx, dy, dz, yaw; gravity centre); cylinders [C, 5]
    (x, y, z0, z1, r), vertical; spheres [S, 4] (x, y, z, r). ``*_id`` [.] int64: the owner id reported
    for a hit (an index into the caller's list of surfaces)."""

    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    box_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    cylinders: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    cylinder_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    spheres: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    sphere_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def bounding_spheres(self) -> Tuple[np.ndarray, np.ndarray]:
        """Centres [K, 3] and radii [K] of all primitives, in the order boxes, cylinders, spheres."""
        bc = self.boxes[:, :3]
        br = 0.5 * np.linalg.norm(self.boxes[:, 3:6], axis=1)
        cc = np.c_[self.cylinders[:, :2], (self.cylinders[:, 2] + self.cylinders[:, 3]) / 2]
        cr = np.hypot(self.cylinders[:, 4], (self.cylinders[:, 3] - self.cylinders[:, 2]) / 2)
        return np.concatenate([bc, cc, self.spheres[:, :3]]), np.concatenate([br, cr, self.spheres[:, 3]])


def concat_primitives(parts: List[Primitives]) -> Primitives:
    return Primitives(*[np.concatenate([getattr(p, f) for p in parts]) for f in
                        ("boxes", "box_id", "cylinders", "cylinder_id", "spheres", "sphere_id")])


def ray_box(o: np.ndarray, d: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Slab test: o [K, 3], d [K, 3] (unit) against boxes [K, 7] pairwise -> entry distance [K] (inf: miss)."""
    c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
    rx, ry, rz = o[:, 0] - boxes[:, 0], o[:, 1] - boxes[:, 1], o[:, 2] - boxes[:, 2]
    local_o = (c * rx + s * ry, -s * rx + c * ry, rz)
    local_d = (c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2])
    tmin = np.zeros(len(boxes))
    tmax = np.full(len(boxes), np.inf)
    for k in range(3):  # the three slabs
        half = boxes[:, 3 + k] * 0.5
        dk = np.where(np.abs(local_d[k]) < _EPS, _EPS, local_d[k])
        inv = 1.0 / dk
        t1 = (-half - local_o[k]) * inv
        t2 = (half - local_o[k]) * inv
        tmin = np.maximum(tmin, np.minimum(t1, t2))
        tmax = np.minimum(tmax, np.maximum(t1, t2))
    inside = tmin <= _EPS  # the origin lies in the box: report the exit
    hit = (tmax >= tmin) & (tmax > _EPS)
    return np.where(hit, np.where(inside, tmax, tmin), np.inf)


def ray_cylinder(o: np.ndarray, d: np.ndarray, cyl: np.ndarray) -> np.ndarray:
    """Vertical finite cylinders [K, 5] (x, y, z0, z1, r) with top cap, pairwise -> distance [K]."""
    px, py = o[:, 0] - cyl[:, 0], o[:, 1] - cyl[:, 1]
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = px * d[:, 0] + py * d[:, 1]
    cc = px * px + py * py - cyl[:, 4] ** 2
    disc = b * b - a * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    z = o[:, 2] + t_side * d[:, 2]
    side_ok = (disc >= 0) & (a > _EPS) & (t_side > _EPS) & (z >= cyl[:, 2]) & (z <= cyl[:, 3]) & (cc > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cap = (cyl[:, 3] - o[:, 2]) / d[:, 2]
        qx, qy = px + t_cap * d[:, 0], py + t_cap * d[:, 1]
    cap_ok = (d[:, 2] < -_EPS) & (t_cap > _EPS) & (qx * qx + qy * qy <= cyl[:, 4] ** 2)
    return np.minimum(np.where(side_ok, t_side, np.inf), np.where(cap_ok, t_cap, np.inf))


def ray_sphere(o: np.ndarray, d: np.ndarray, sph: np.ndarray) -> np.ndarray:
    """Spheres [K, 4] pairwise -> entry distance [K]."""
    oc = sph[:, :3] - o
    b = (oc * d).sum(1)
    cc = (oc * oc).sum(1) - sph[:, 3] ** 2
    disc = b * b - cc
    t = b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (t > _EPS) & (cc > 0), t, np.inf)


@dataclass
class RayGrid:
    """A spinning LiDAR's rays: origin [3] (world), elevations [R] (ascending), azimuth offset of
    column 0 and ``num_cols`` columns over 360 degrees (world yaw included in ``azimuth0``)."""

    origin: np.ndarray
    elevations: np.ndarray
    azimuth0: float
    num_cols: int

    @property
    def azimuths(self) -> np.ndarray:
        return self.azimuth0 + np.arange(self.num_cols) * (2 * np.pi / self.num_cols)

    def directions(self) -> np.ndarray:
        """Unit directions [R * A, 3], row-major (ray = row * num_cols + col)."""
        el = self.elevations[:, None]
        az = self.azimuths[None, :]
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) + 0 * az], -1).reshape(-1, 3)


def candidate_pairs(grid: RayGrid, centres: np.ndarray, radii: np.ndarray, max_range: float
                    ) -> Tuple[np.ndarray, np.ndarray]:
    """(ray index [K], primitive index [K]) for every ray that may hit each bounding sphere."""
    rel = centres - grid.origin
    dist = np.linalg.norm(rel, axis=1)
    inside = dist <= radii + 1e-6
    half = np.where(inside, np.pi, np.arcsin(np.clip(radii / np.maximum(dist, 1e-9), 0, 1)))
    near = (dist - radii) < max_range
    az = np.arctan2(rel[:, 1], rel[:, 0])
    el = np.arcsin(np.clip(rel[:, 2] / np.maximum(dist, 1e-9), -1, 1))
    step = 2 * np.pi / grid.num_cols
    c0 = np.floor((az - half - grid.azimuth0) / step).astype(np.int64)
    c1 = np.ceil((az + half - grid.azimuth0) / step).astype(np.int64)
    ncol = np.minimum(c1 - c0 + 1, grid.num_cols)
    r0 = np.searchsorted(grid.elevations, el - half, side="left")
    r1 = np.searchsorted(grid.elevations, el + half, side="right") - 1
    r0 = np.where(inside, 0, r0)
    r1 = np.where(inside, len(grid.elevations) - 1, r1)
    nrow = np.maximum(r1 - r0 + 1, 0)
    n = np.where(near, ncol * nrow, 0)
    total = int(n.sum())
    prim = np.repeat(np.arange(len(n)), n)
    local = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
    col = (c0[prim] + local % ncol[prim]) % grid.num_cols
    row = r0[prim] + local // ncol[prim]
    return row * grid.num_cols + col, prim


def cast_grid(grid: RayGrid, prims: Primitives, dense_boxes: Optional[np.ndarray] = None,
              dense_id: Optional[np.ndarray] = None, ground_z: Optional[float] = 0.0, ground_id: int = -2,
              max_range: float = 100.0) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cast all rays of ``grid``: returns directions [R*A, 3], distance [R*A] (inf: no hit) and hit
    owner id [R*A] (-1: none; ``ground_id`` for the ground plane z = ``ground_z``)."""
    dirs = grid.directions()
    nr = len(dirs)
    o = grid.origin
    best = np.full(nr, np.inf)
    owner = np.full(nr, -1, dtype=np.int64)
    if ground_z is not None:
        with np.errstate(divide="ignore"):
            tg = (ground_z - o[2]) / dirs[:, 2]
        tg = np.where((dirs[:, 2] < -_EPS) & (tg > 0), tg, np.inf)
        owner = np.where(np.isfinite(tg), ground_id, owner)
        best = tg
    if dense_boxes is not None and len(dense_boxes):
        k = len(dense_boxes)
        ri = np.repeat(np.arange(nr), k)
        bi = np.tile(np.arange(k), nr)
        t = ray_box(np.broadcast_to(o, (len(ri), 3)), dirs[ri], dense_boxes[bi]).reshape(nr, k)
        j = t.argmin(1)
        tj = t[np.arange(nr), j]
        better = tj < best
        best = np.where(better, tj, best)
        owner = np.where(better, dense_id[j], owner)
    centres, radii = prims.bounding_spheres()
    if len(radii):
        ray, prim = candidate_pairs(grid, centres, radii, max_range)
        nb, nc = len(prims.boxes), len(prims.cylinders)
        t = np.full(len(ray), np.inf)
        ids = np.concatenate([prims.box_id, prims.cylinder_id, prims.sphere_id])[prim]
        for lo, hi, fn, arr in ((0, nb, ray_box, prims.boxes), (nb, nb + nc, ray_cylinder, prims.cylinders),
                                (nb + nc, len(radii), ray_sphere, prims.spheres)):
            m = (prim >= lo) & (prim < hi)
            if m.any():
                t[m] = fn(np.broadcast_to(o, (int(m.sum()), 3)), dirs[ray[m]], arr[prim[m] - lo])
        ok = np.isfinite(t) & (t < best[ray])
        ray, t, ids = ray[ok], t[ok], ids[ok]
        if len(ray):
            tt = torch.from_numpy(t)
            tmin = torch.full((nr,), float("inf"), dtype=tt.dtype).scatter_reduce(
                0, torch.from_numpy(ray), tt, reduce="amin", include_self=True).numpy()
            win = t == tmin[ray]
            owner[ray[win]] = ids[win]
            best = np.minimum(best, tmin)
    best = np.where(best <= max_range, best, np.inf)
    owner = np.where(np.isfinite(best), owner, -1)
    return dirs, best, owner
