"""GlobalRotScaleTrans: one random yaw rotation, scaling and translation of the whole scene."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ...registry import TRANSFORMS
from .sample_selection import SeededTransform


def rotate_scene(sample: dict, angle: float) -> dict:
    """Rotate points and boxes by ``angle`` (rad, counter-clockwise about +z); velocities rotate too."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]], dtype=np.float32)
    pts = sample["points"].copy()
    pts[:, :2] = pts[:, :2] @ rot.T
    sample["points"] = pts
    if "gt_boxes" in sample and len(sample["gt_boxes"]):
        b = sample["gt_boxes"].copy()
        b[:, :2] = b[:, :2] @ rot.T
        b[:, 6] = (b[:, 6] + angle + np.pi) % (2 * np.pi) - np.pi
        if b.shape[1] >= 9:
            b[:, 7:9] = b[:, 7:9] @ rot.T
        sample["gt_boxes"] = b
    if "gt_centers" in sample and len(sample["gt_centers"]):
        sample["gt_centers"] = sample["gt_centers"] @ rot.T
    return sample


@TRANSFORMS.register()
class GlobalRotScaleTrans(SeededTransform):
    """Rotate by U(rot_range) rad, scale by U(scale_ratio_range), translate by N(0, translation_std) m.

    Box centres, sizes, yaw and velocity columns (``gt_boxes[:, 7:9]``) follow the points.
    """

    def __init__(self, rot_range: Sequence[float] = (-0.78539816, 0.78539816),
                 scale_ratio_range: Sequence[float] = (0.95, 1.05), translation_std: Sequence[float] = (0, 0, 0),
                 seed: Optional[int] = None):
        super().__init__(seed)
        self.rot_range = tuple(rot_range)
        self.scale_range = tuple(scale_ratio_range)
        self.translation_std = np.broadcast_to(np.asarray(translation_std, dtype=np.float64), (3,))

    def __call__(self, sample: dict) -> dict:
        rng = self.rng(sample)
        angle = rng.uniform(*self.rot_range)
        scale = rng.uniform(*self.scale_range)
        shift = rng.normal(0.0, 1.0, 3) * self.translation_std
        sample = rotate_scene(sample, angle)
        pts = sample["points"]
        pts[:, :3] = pts[:, :3] * scale + shift.astype(np.float32)
        if "gt_boxes" in sample and len(sample["gt_boxes"]):
            b = sample["gt_boxes"]
            b[:, :6] *= scale
            b[:, :3] += shift.astype(np.float32)
            if b.shape[1] >= 9:
                b[:, 7:9] *= scale
        sample.setdefault("meta", {})["aug_rot_scale_trans"] = (float(angle), float(scale), shift.tolist())
        return sample
