"""2D laser sensor presets: beam grid, rate, range limits and noise of the scanners in the thesis.

``drow``: SICK S300 of the DROW dataset, 450 beams on the DROW loader grid
``linspace(-112.25°, +112.25°, 450)`` (0.5° steps), 37 cm above the floor. The real recordings run at
12.5-15 Hz; we use 12.5 Hz. ``jrdb``: the merged 360° laser of JackRabbot, 1091 beams on
``linspace(-pi, pi, 1091)``. Angles are CCW from the sensor's +x (forward) axis, +y to the left.
"""
from __future__ import annotations

import copy
from typing import Any, Dict

import numpy as np

LASER2D_PRESETS: Dict[str, Dict[str, Any]] = {
    "drow": dict(num_beams=450, fov_deg=224.5, rate_hz=12.5, max_range=29.96, min_range=0.05,
                 height=0.37, range_noise=0.015, dropout_prob=0.01, mixed_pixel_prob=0.4),
    "jrdb": dict(num_beams=1091, fov_deg=360.0, rate_hz=15.0, max_range=29.96, min_range=0.05,
                 height=0.35, range_noise=0.02, dropout_prob=0.01, mixed_pixel_prob=0.4),
}


def laser2d_preset(name: str) -> Dict[str, Any]:
    """A copy of the preset ``name`` (``KeyError`` naming the known presets otherwise)."""
    if name not in LASER2D_PRESETS:
        raise KeyError(f"unknown 2D laser preset {name!r}; known: {sorted(LASER2D_PRESETS)}")
    return copy.deepcopy(LASER2D_PRESETS[name])


def beam_angles(num_beams: int, fov_deg: float) -> np.ndarray:
    """Beam angles [P] in radians, symmetric about 0, both ends included (the DROW/JRDB loader grids)."""
    half = np.deg2rad(fov_deg) / 2.0
    return np.linspace(-half, half, num_beams).astype(np.float32)
