"""Random indoor floor plans for 2D-laser worlds: corridors, rooms and halls with doors and clutter.

Everything is described at the laser's height (about 35 cm) as circles and segments in a world frame
(metres): walls with door gaps and the rooms behind them, pillars, table and chair legs, pedestal
tables, bins, poles and cabinets. Thin table/chair legs, poles and pedestals are deliberately the same
size as human legs (2-8 cm radius): this is the clutter that makes person detection in 2D hard.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

import numpy as np

from .raycast2d import rectangle_segments

CIRCLE_KINDS = ("pillar", "table_leg", "chair_leg", "pedestal", "bin", "pole")
SEGMENT_KINDS = ("wall", "back_wall", "cabinet", "pillar_box")


@dataclass
class Layout2D:
    """A static floor plan.

    free_box: (xmin, ymin, xmax, ymax) walkable area inside the outer walls.
    circles [C, 3] (x, y, r) and circle_kind [C] (index into ``CIRCLE_KINDS``);
    segments [S, 4] (x1, y1, x2, y2) and segment_kind [S] (index into ``SEGMENT_KINDS``);
    keepout [K, 3] (x, y, r): discs that walking people and the robot steer around.
    """

    kind: str
    free_box: np.ndarray
    circles: np.ndarray
    circle_kind: np.ndarray
    segments: np.ndarray
    segment_kind: np.ndarray
    keepout: np.ndarray


@dataclass
class _Builder:
    circles: List[np.ndarray] = field(default_factory=list)
    circle_kind: List[np.ndarray] = field(default_factory=list)
    segments: List[np.ndarray] = field(default_factory=list)
    segment_kind: List[np.ndarray] = field(default_factory=list)
    keepout: List[np.ndarray] = field(default_factory=list)

    def add_circles(self, xyr, kind):
        xyr = np.asarray(xyr, dtype=np.float64).reshape(-1, 3)
        self.circles.append(xyr)
        self.circle_kind.append(np.full(len(xyr), CIRCLE_KINDS.index(kind)))

    def add_segments(self, seg, kind):
        seg = np.asarray(seg, dtype=np.float64).reshape(-1, 4)
        self.segments.append(seg)
        self.segment_kind.append(np.full(len(seg), SEGMENT_KINDS.index(kind)))

    def add_keepout(self, x, y, r):
        self.keepout.append(np.array([[x, y, r]], dtype=np.float64))

    def free(self, x, y, r) -> bool:
        """True when a disc of radius r at (x, y) overlaps no keep-out disc placed so far."""
        if not self.keepout:
            return True
        k = np.concatenate(self.keepout)
        return bool(np.all(np.hypot(k[:, 0] - x, k[:, 1] - y) > k[:, 2] + r))

    @staticmethod
    def _cat(parts, width, dtype=np.float64):
        return np.concatenate(parts).astype(dtype) if parts else np.zeros((0, width), dtype)


def _wall_with_doors(rng, a, b, normal, builder, door_rate):
    """Wall from a to b (2-vectors) with door gaps; behind a gap, sometimes the far wall of a room."""
    length = float(np.linalg.norm(b - a))
    u = (b - a) / length
    n_doors = rng.poisson(length * door_rate)
    widths = rng.uniform(0.8, 1.8, n_doors)
    starts = np.sort(rng.uniform(0.3, max(length - 2.1, 0.31), n_doors))
    cursor = 0.0
    for s, w in zip(starts, widths):
        if s < cursor + 0.3 or s + w > length - 0.1:
            continue
        builder.add_segments(np.r_[a + u * cursor, a + u * s], "wall")
        if rng.random() < 0.75:  # the room behind the door: two jambs and a back wall
            depth = rng.uniform(1.0, 5.0)
            p0, p1 = a + u * s, a + u * (s + w)
            q0, q1 = p0 - u * 1.0 - normal * depth, p1 + u * 1.0 - normal * depth
            builder.add_segments(np.r_[q0, q1], "back_wall")
            builder.add_segments(np.r_[p0, p0 - normal * 0.1], "wall")
            builder.add_segments(np.r_[p1, p1 - normal * 0.1], "wall")
        cursor = s + w
    builder.add_segments(np.r_[a + u * cursor, b], "wall")


def make_indoor_layout(rng: np.random.Generator, kind: str = None) -> Layout2D:
    """Sample one floor plan; ``kind`` in {'corridor', 'room', 'hall'} or None for a random one."""
    kind = kind or str(rng.choice(["corridor", "room", "hall"], p=[0.4, 0.35, 0.25]))
    if kind == "corridor":
        size = np.array([rng.uniform(14, 35), rng.uniform(2.2, 4.5)])
    elif kind == "room":
        size = rng.uniform(5, 12, 2)
    elif kind == "hall":
        size = rng.uniform(12, 25, 2)
    else:
        raise ValueError(f"unknown layout kind {kind!r}; use 'corridor', 'room' or 'hall'")
    hx, hy = size / 2
    b = _Builder()
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    normals = np.array([[0, 1], [-1, 0], [0, -1], [1, 0]], dtype=np.float64)  # pointing inwards
    for i in range(4):
        _wall_with_doors(rng, corners[i], corners[(i + 1) % 4], normals[i], b, door_rate=0.12)

    area = size[0] * size[1]

    def spot(r, margin=0.3, tries=30):
        if margin + r >= min(hx, hy):
            return None
        for _ in range(tries):
            x = rng.uniform(-hx + margin + r, hx - margin - r)
            y = rng.uniform(-hy + margin + r, hy - margin - r)
            if b.free(x, y, r):
                return x, y
        return None

    # Cabinets and shelves against the walls (segments), so walls are not perfectly straight.
    for _ in range(rng.poisson(area / 25)):
        w, d = rng.uniform(0.5, 2.0), rng.uniform(0.3, 0.6)
        side = rng.integers(4)
        t = rng.uniform(-0.5, 0.5)
        if side in (0, 2):
            cx, cy = t * (2 * hx - w), (-hy + d / 2) if side == 0 else (hy - d / 2)
            sz = (w, d)
        else:
            cx, cy = (hx - d / 2) if side == 1 else (-hx + d / 2), t * (2 * hy - w)
            sz = (d, w)
        b.add_segments(rectangle_segments([cx, cy], sz, 0.0), "cabinet")
        b.add_keepout(cx, cy, 0.5 * np.hypot(*sz) + 0.15)

    # Pillars: round or square.
    for _ in range(rng.poisson(area / 40 + (1 if kind != "room" else 0))):
        r = rng.uniform(0.12, 0.3)
        p = spot(r + 0.3)
        if p is None:
            continue
        if rng.random() < 0.6:
            b.add_circles([p[0], p[1], r], "pillar")
        else:
            b.add_segments(rectangle_segments(p, [2 * r, 2 * r], rng.uniform(0, np.pi)), "pillar_box")
        b.add_keepout(p[0], p[1], r * 1.5 + 0.15)

    # Tables (four legs or one pedestal) with chairs around them.
    for _ in range(rng.poisson(area / 18)):
        tl, tw = rng.uniform(0.6, 1.6), rng.uniform(0.6, 1.0)
        rad = 0.5 * np.hypot(tl, tw)
        p = spot(rad + 0.5)
        if p is None:
            continue
        yaw = rng.uniform(0, np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, -s], [s, c]])
        if rng.random() < 0.3:
            b.add_circles([p[0], p[1], rng.uniform(0.035, 0.08)], "pedestal")
        else:
            leg_r = rng.uniform(0.018, 0.04)
            local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * (np.array([tl, tw]) / 2 - 0.06)
            legs = local @ rot.T + np.array(p)
            b.add_circles(np.c_[legs, np.full(4, leg_r)], "table_leg")
        n_chairs = rng.integers(0, 5)
        for k in range(n_chairs):
            ang = yaw + k * np.pi / 2 + rng.normal(0, 0.2)
            dist = (tl if k % 2 == 0 else tw) / 2 + rng.uniform(0.15, 0.45)
            cc = np.array(p) + dist * np.array([np.cos(ang), np.sin(ang)])
            _add_chair(rng, b, cc, ang + rng.normal(0, 0.4))
        b.add_keepout(p[0], p[1], rad + 0.55)

    # Loose chairs, bins, poles/coat stands/walker frames.
    for _ in range(rng.poisson(area / 30)):
        p = spot(0.35)
        if p is not None:
            _add_chair(rng, b, np.array(p), rng.uniform(-np.pi, np.pi))
            b.add_keepout(p[0], p[1], 0.35)
    for _ in range(rng.poisson(area / 35 + 0.5)):
        r = rng.uniform(0.1, 0.22)
        p = spot(r + 0.1)
        if p is not None:
            b.add_circles([p[0], p[1], r], "bin")
            b.add_keepout(p[0], p[1], r + 0.2)
    for _ in range(rng.poisson(area / 30 + 0.5)):
        p = spot(0.2)
        if p is None:
            continue
        if rng.random() < 0.5:  # a single leg-sized pole
            b.add_circles([p[0], p[1], rng.uniform(0.02, 0.07)], "pole")
        else:  # two leg-sized poles a stride apart (walking frame, coat stand pair, stool)
            ang = rng.uniform(0, np.pi)
            off = 0.5 * rng.uniform(0.2, 0.5) * np.array([np.cos(ang), np.sin(ang)])
            r = rng.uniform(0.02, 0.06)
            b.add_circles([[p[0] + off[0], p[1] + off[1], r], [p[0] - off[0], p[1] - off[1], r]], "pole")
        b.add_keepout(p[0], p[1], 0.35)

    return Layout2D(kind=kind, free_box=np.array([-hx, -hy, hx, hy]),
                    circles=b._cat(b.circles, 3), circle_kind=b._cat(b.circle_kind, 1, np.int64).reshape(-1),
                    segments=b._cat(b.segments, 4), segment_kind=b._cat(b.segment_kind, 1, np.int64).reshape(-1),
                    keepout=b._cat(b.keepout, 3))


def _add_chair(rng, b: _Builder, center, yaw):
    side = rng.uniform(0.36, 0.46)
    leg_r = rng.uniform(0.01, 0.025)
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * (side / 2)
    legs = local @ np.array([[c, -s], [s, c]]).T + center
    b.add_circles(np.c_[legs, np.full(4, leg_r)], "chair_leg")
