"""A ScanNet-like labelled room written by the tests (points x, y, z, r, g, b + semantic labels).

Floor (0), walls (1), a table (2: top + four legs), a chair-sized box (3) and a cabinet (4), sampled
as surface points with a little noise; colours depend on the class plus noise. A few points are
unlabelled (-1), as in ScanNet.
"""
import numpy as np

CLASSES = ("floor", "wall", "table", "chair", "cabinet")


def _box_surface(rng, lo, hi, n):
    """``n`` points on the surface of the axis-aligned box ``lo..hi`` (bottom face left out)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = rng.uniform(lo, hi, size=(n, 3))
    face = rng.integers(0, 5, size=n)  # 0..3 sides, 4 top
    axis = np.where(face < 2, 0, np.where(face < 4, 1, 2))
    side = np.where(face == 4, 1, face % 2)
    pts[np.arange(n), axis] = np.where(side == 1, hi[axis], lo[axis])
    return pts


def make_room(seed=0, size=2.0, height=1.0, density=400):
    """Points ``float32 [N, 6]`` (xyz metres, rgb in 0..1) and labels ``int64 [N]``."""
    rng = np.random.default_rng(seed)
    parts, labels = [], []

    def add(pts, label):
        parts.append(pts)
        labels.append(np.full(len(pts), label))

    n_floor = int(density * size * size)
    add(np.c_[rng.uniform(0, size, (n_floor, 2)), np.zeros(n_floor)], 0)
    n_wall = int(density * size * height)
    for axis, val in ((0, 0.0), (0, size), (1, 0.0), (1, size)):
        w = rng.uniform(0, size, (n_wall, 3))
        w[:, 2] = rng.uniform(0, height, n_wall)
        w[:, axis] = val
        add(w, 1)
    add(_box_surface(rng, (0.6, 0.6, 0.45), (1.3, 1.1, 0.5), 500), 2)
    for cx, cy in ((0.62, 0.62), (1.28, 0.62), (0.62, 1.08), (1.28, 1.08)):
        add(_box_surface(rng, (cx - 0.02, cy - 0.02, 0.0), (cx + 0.02, cy + 0.02, 0.45), 60), 2)
    add(_box_surface(rng, (1.5, 0.3, 0.0), (1.8, 0.6, 0.45), 400), 3)
    add(_box_surface(rng, (0.1, 1.5, 0.0), (0.5, 1.9, 0.8), 500), 4)
    xyz = np.concatenate(parts) + rng.normal(0, 0.005, size=(sum(map(len, parts)), 3))
    lab = np.concatenate(labels).astype(np.int64)
    palette = np.array([[0.5, 0.4, 0.3], [0.9, 0.9, 0.85], [0.6, 0.3, 0.1], [0.2, 0.3, 0.7], [0.7, 0.7, 0.2]])
    rgb = np.clip(palette[lab] + rng.normal(0, 0.05, size=(len(lab), 3)), 0, 1)
    lab[rng.random(len(lab)) < 0.01] = -1
    order = rng.permutation(len(lab))
    return np.c_[xyz, rgb].astype(np.float32)[order], lab[order]
