"""Sensor effects on ideal 2D ranges: Gaussian range noise, mixed pixels at depth edges, dropouts.

A *no return* (nothing hit within ``max_range``, or a dropped beam) is written as ``no_return_value``
(by default the preset's ``max_range``, 29.96 m, the DROW dataset's N/A value), so scans never hold
inf or NaN.
"""
from __future__ import annotations

import numpy as np


def apply_scan_noise(ranges: np.ndarray, rng: np.random.Generator, range_noise: float = 0.015,
                     dropout_prob: float = 0.01, mixed_pixel_prob: float = 0.4, edge_jump: float = 0.5,
                     max_range: float = 29.96, min_range: float = 0.05,
                     no_return_value: float = None) -> np.ndarray:
    """Noisy float32 ranges [P] from ideal ranges [P] (``inf`` = no hit).

    Mixed pixels: where neighbouring beams differ by more than ``edge_jump`` metres the footprint of
    the beam straddles both surfaces; with probability ``mixed_pixel_prob`` the nearer beam of the
    pair returns a range between the two (the "veiling" points real scanners produce at edges).
    """
    no_return = max_range if no_return_value is None else no_return_value
    p = len(ranges)
    r = np.asarray(ranges, dtype=np.float64).copy()
    noise = rng.standard_normal(p)
    u_drop = rng.random(p)
    u_mix = rng.random(p)
    u_mid = rng.random(p)
    valid = np.isfinite(r) & (r <= max_range) & (r >= min_range)
    # Sensor noise grows slightly with range (spot size), as on SICK/Hokuyo/Velodyne datasheets.
    r = r + noise * range_noise * (1.0 + np.where(valid, r, 0.0) / 20.0)
    if mixed_pixel_prob > 0 and p > 1:
        both = valid[:-1] & valid[1:]
        left, right = np.where(both, r[:-1], 0.0), np.where(both, r[1:], 0.0)
        edge = both & (np.abs(left - right) > edge_jump) & (u_mix[:-1] < mixed_pixel_prob)
        near_is_left = left < right
        idx = np.nonzero(edge)[0]
        target = np.where(near_is_left[idx], idx, idx + 1)
        lo = np.minimum(left[idx], right[idx])
        hi = np.maximum(left[idx], right[idx])
        r[target] = lo + u_mid[idx] * (hi - lo)
    valid &= u_drop >= dropout_prob
    r = np.where(valid, np.clip(r, min_range, max_range), no_return)
    return r.astype(np.float32)
