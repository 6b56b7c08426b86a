"""Furniture for synthetic rooms, built from axis-aligned boxes ("parts") in an object frame.

Every builder returns parts [K, 6] (cx, cy, cz, sx, sy, sz) with the footprint centred on the origin
and the bottom at z = 0 (z up, metres). The back of wall-standing furniture faces +y, so placing it
against a wall is a rotation by a multiple of 90 degrees. Sizes follow common furniture dimensions.
"""
from __future__ import annotations

import numpy as np


def _part(cx, cy, cz, sx, sy, sz):
    return [cx, cy, cz, sx, sy, sz]


def _legs(sx, sy, h, t, inset=0.03):
    ox, oy = sx / 2 - inset - t / 2, sy / 2 - inset - t / 2
    return [_part(x, y, h / 2, t, t, h) for x in (-ox, ox) for y in (-oy, oy)]


def table(rng, desk=False):
    sx = rng.uniform(1.0, 1.6) if desk else rng.uniform(0.8, 2.0)
    sy = rng.uniform(0.55, 0.8) if desk else rng.uniform(0.7, 1.1)
    h, top = rng.uniform(0.7, 0.78), rng.uniform(0.03, 0.05)
    parts = [_part(0, 0, h - top / 2, sx, sy, top)] + _legs(sx, sy, h - top, rng.uniform(0.04, 0.07))
    if desk and rng.random() < 0.6:  # a drawer block under one side
        w = rng.uniform(0.35, 0.45)
        parts.append(_part(sx / 2 - w / 2 - 0.02, 0, (h - top) / 2, w, sy - 0.06, h - top))
    return np.array(parts)


def coffee_table(rng):
    sx, sy, h = rng.uniform(0.8, 1.3), rng.uniform(0.5, 0.7), rng.uniform(0.35, 0.48)
    return np.array([_part(0, 0, h - 0.02, sx, sy, 0.04)] + _legs(sx, sy, h - 0.04, 0.05))


def chair(rng):
    w, seat_h, back_h = rng.uniform(0.4, 0.5), rng.uniform(0.42, 0.48), rng.uniform(0.35, 0.5)
    t = rng.uniform(0.03, 0.045)
    return np.array([_part(0, 0, seat_h - 0.025, w, w, 0.05),
                     _part(0, w / 2 - 0.025, seat_h + back_h / 2, w, 0.05, back_h)] + _legs(w, w, seat_h - 0.05, t, 0.01))


def sofa(rng):
    sx, sy = rng.uniform(1.6, 2.4), rng.uniform(0.8, 1.0)
    seat_h, back_h, arm = rng.uniform(0.4, 0.48), rng.uniform(0.35, 0.5), rng.uniform(0.12, 0.22)
    return np.array([_part(0, -0.1, seat_h / 2, sx - 2 * arm, sy - 0.2, seat_h),
                     _part(0, sy / 2 - 0.1, (seat_h + back_h) / 2, sx, 0.2, seat_h + back_h),
                     _part(-sx / 2 + arm / 2, -0.1, (seat_h + 0.2) / 2, arm, sy - 0.2, seat_h + 0.2),
                     _part(sx / 2 - arm / 2, -0.1, (seat_h + 0.2) / 2, arm, sy - 0.2, seat_h + 0.2)])


def bed(rng):
    sx, sy = rng.uniform(0.9, 1.8), rng.uniform(1.9, 2.1)
    h = rng.uniform(0.45, 0.6)
    head = rng.uniform(0.8, 1.1)
    # Long axis along y: the headboard stands against the wall (+y).
    return np.array([_part(0, -0.03, h / 2, sx, sy - 0.06, h),
                     _part(0, sy / 2 - 0.03, head / 2, sx + 0.04, 0.06, head),
                     _part(0, sy / 2 - 0.35, h + 0.07, sx * 0.8, 0.4, 0.14)])  # pillow


def cabinet(rng):
    sx, sy, h = rng.uniform(0.4, 1.2), rng.uniform(0.4, 0.6), rng.uniform(0.6, 1.1)
    return np.array([_part(0, 0, h / 2, sx, sy, h)])


def bookshelf(rng):
    sx, sy, h = rng.uniform(0.7, 1.4), rng.uniform(0.28, 0.4), rng.uniform(1.4, 2.2)
    t = 0.02
    n = int(rng.integers(3, 6))
    parts = [_part(-sx / 2 + t / 2, 0, h / 2, t, sy, h), _part(sx / 2 - t / 2, 0, h / 2, t, sy, h),
             _part(0, sy / 2 - t / 2, h / 2, sx, t, h)]
    parts += [_part(0, 0, z, sx - 2 * t, sy - t, t) for z in np.linspace(0.05, h - t / 2, n + 1)]
    # Rows of books: boxes of random depth on each shelf.
    for z0, z1 in zip(np.linspace(0.05, h, n + 1)[:-1], np.linspace(0.05, h, n + 1)[1:]):
        bh = min(z1 - z0 - 0.04, rng.uniform(0.18, 0.28))
        if rng.random() < 0.8 and bh > 0.05:
            parts.append(_part(0, sy / 2 - 0.14, z0 + bh / 2 + t, sx * rng.uniform(0.5, 0.95), 0.22, bh))
    return np.array(parts)


def counter(rng):
    sx, sy, h = rng.uniform(1.2, 3.0), rng.uniform(0.55, 0.65), rng.uniform(0.86, 0.92)
    return np.array([_part(0, 0, h / 2, sx, sy, h)])


def refrigerator(rng):
    sx = rng.uniform(0.6, 0.9)
    return np.array([_part(0, 0, 0.9, sx, rng.uniform(0.6, 0.75), rng.uniform(1.6, 1.9))])


def toilet(rng):
    return np.array([_part(0, -0.1, 0.2, 0.38, 0.5, 0.4), _part(0, 0.18, 0.4, 0.45, 0.2, 0.8)])


def sink(rng):
    sx, sy = rng.uniform(0.45, 0.7), rng.uniform(0.4, 0.5)
    return np.array([_part(0, 0, 0.4, sx, sy, 0.8), _part(0, 0, 0.84, sx, sy, 0.08)])


def bathtub(rng):
    sx, sy, h = rng.uniform(1.5, 1.8), rng.uniform(0.7, 0.8), rng.uniform(0.5, 0.6)
    t = 0.06
    return np.array([_part(0, 0, 0.05, sx, sy, 0.1), _part(-sx / 2 + t / 2, 0, h / 2, t, sy, h),
                     _part(sx / 2 - t / 2, 0, h / 2, t, sy, h), _part(0, -sy / 2 + t / 2, h / 2, sx, t, h),
                     _part(0, sy / 2 - t / 2, h / 2, sx, t, h)])


def other_furniture(rng):
    """Nightstands, ottomans, boxes, stands: one or two stacked boxes."""
    sx, sy, h = rng.uniform(0.35, 0.8), rng.uniform(0.35, 0.6), rng.uniform(0.35, 0.9)
    parts = [_part(0, 0, h / 2, sx, sy, h)]
    if rng.random() < 0.3:
        parts.append(_part(0, 0, h + 0.1, sx * 0.5, sy * 0.5, 0.2))
    return np.array(parts)


# name -> (builder, class name, stands against a wall)
FURNITURE = {
    "bed": (bed, "bed", True), "cabinet": (cabinet, "cabinet", True), "chair": (chair, "chair", False),
    "sofa": (sofa, "sofa", True), "table": (table, "table", False), "coffee_table": (coffee_table, "table", False),
    "desk": (lambda rng: table(rng, desk=True), "desk", True), "bookshelf": (bookshelf, "bookshelf", True),
    "counter": (counter, "counter", True), "refrigerator": (refrigerator, "refrigerator", True),
    "toilet": (toilet, "toilet", True), "sink": (sink, "sink", True), "bathtub": (bathtub, "bathtub", True),
    "other": (other_furniture, "otherfurniture", False), "nightstand": (other_furniture, "otherfurniture", True),
}
