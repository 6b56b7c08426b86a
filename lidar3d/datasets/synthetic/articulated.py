"""Articulated 3D bodies for pedestrians and cyclists, as boxes, vertical cylinders and spheres.

A pedestrian of height H: two legs (cylinders from the ground to 0.47 H, placed where the 2D gait of
:class:`.crowd.CrowdTrack` puts them), a torso box (0.47 H to 0.82 H), two arms swinging against the
legs, and a spherical head. A cyclist: a thin bike box, the rider's legs, torso and head. Every
function is vectorised over objects and returns world-frame primitives plus the constant 7-DoF box
(x, y, z, dx, dy, dz, yaw; gravity centre, z up from the ground at 0) that encloses every pose.
"""
from __future__ import annotations

from typing import Dict, Tuple

import numpy as np

from .crowd import CrowdTrack


def person_shapes(rng: np.random.Generator, n: int) -> Dict[str, np.ndarray]:
    """Per-person body dimensions (metres): height, torso width/depth, arm radius, head radius."""
    height = np.clip(rng.normal(1.72, 0.1, n), 1.45, 2.0)
    return dict(height=height, torso_w=rng.uniform(0.32, 0.44, n), torso_d=rng.uniform(0.18, 0.26, n),
                arm_r=rng.uniform(0.035, 0.05, n), head_r=rng.uniform(0.095, 0.115, n))


def person_primitives(track: CrowdTrack, shapes: Dict[str, np.ndarray], step: int
                      ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pedestrian parts at ``step``: cylinders [N, 4, 5] (2 legs, 2 arms), torso boxes [N, 7], heads [N, 4],
    and the enclosing boxes [N, 7]."""
    n = track.num_persons
    h = shapes["height"]
    legs = track.legs(step)                                            # [N, 2, 3] (x, y, r)
    c, yaw = track.centers[step].astype(np.float64), track.headings[step].astype(np.float64)
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    lat = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
    hip = 0.47 * h
    leg_cyl = np.concatenate([legs[..., :2], np.zeros((n, 2, 1)), np.repeat(hip[:, None, None], 2, 1),
                              legs[..., 2:]], -1)
    amp = track.swing * np.clip(track.speeds[step] / 1.2, 0, 1) * 0.6
    swing = amp * np.sin(track.phase[step])                             # arms swing against the legs
    side = (shapes["torso_w"] / 2 + shapes["arm_r"] + 0.01)[:, None]
    arm_xy = np.stack([c - swing[:, None] * fwd + side * lat, c + swing[:, None] * fwd - side * lat], 1)
    arm_cyl = np.concatenate([arm_xy, np.repeat((0.45 * h)[:, None, None], 2, 1),
                              np.repeat((0.8 * h)[:, None, None], 2, 1),
                              np.repeat(shapes["arm_r"][:, None, None], 2, 1)], -1)
    torso = np.c_[c, 0.645 * h, shapes["torso_d"], shapes["torso_w"], 0.35 * h, yaw]
    head = np.c_[c, 0.94 * h - shapes["head_r"] * 0.5, shapes["head_r"]]
    reach = np.maximum.reduce([track.swing + track.leg_radius + np.abs(track.stance), shapes["torso_d"] / 2,
                               track.swing * 0.6 + shapes["arm_r"]])
    width = np.maximum(track.hip_half + track.leg_radius, side[:, 0] + shapes["arm_r"])
    box = np.c_[c, (h + 0.02) / 2, 2 * reach + 0.02, 2 * width + 0.02, h + 0.02, yaw]
    return np.concatenate([leg_cyl, arm_cyl], 1), torso, head, box


def cyclist_primitives(xy: np.ndarray, yaw: np.ndarray, phase: np.ndarray
                       ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cyclists at positions xy [N, 2] heading yaw [N]: rider legs cylinders [N, 2, 5], boxes
    [N, 2, 7] (bike frame with wheels, rider torso), heads [N, 4], enclosing boxes [N, 7]."""
    n = len(xy)
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    lat = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
    bike = np.c_[xy, np.full(n, 0.5), np.full(n, 1.7), np.full(n, 0.08), np.full(n, 0.9), yaw]
    torso_c = xy - 0.15 * fwd
    torso = np.c_[torso_c, np.full(n, 1.35), np.full(n, 0.3), np.full(n, 0.4), np.full(n, 0.5), yaw]
    pedal = 0.15 * np.sin(phase)
    legs = np.stack([np.c_[xy + pedal[:, None] * fwd + 0.14 * lat, np.full(n, 0.25), np.full(n, 1.05), np.full(n, 0.06)],
                     np.c_[xy - pedal[:, None] * fwd - 0.14 * lat, np.full(n, 0.25), np.full(n, 1.05), np.full(n, 0.06)]], 1)
    head = np.c_[xy - 0.05 * fwd, np.full(n, 1.72), np.full(n, 0.11)]
    box = np.c_[xy, np.full(n, 0.92), np.full(n, 1.8), np.full(n, 0.6), np.full(n, 1.84), yaw]
    return legs, np.stack([bike, torso], 1), head, box


def car_primitives(xy: np.ndarray, yaw: np.ndarray, dims: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Cars: dims [N, 3] (length, width, height) -> boxes [N, 2, 7] (body, cabin), enclosing boxes [N, 7].
    The body floats 0.2 m above the ground, where the wheels would be."""
    n = len(xy)
    length, width, height = dims[:, 0], dims[:, 1], dims[:, 2]
    body_h = 0.55 * height - 0.2
    body = np.c_[xy, 0.2 + body_h / 2, length, width, body_h, yaw]
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    cab_h = height - 0.2 - body_h
    cabin = np.c_[xy - 0.08 * length[:, None] * fwd, 0.2 + body_h + cab_h / 2, 0.55 * length, 0.92 * width, cab_h, yaw]
    box = np.c_[xy, height / 2, length, width, height, yaw]
    return np.stack([body, cabin], 1), box
