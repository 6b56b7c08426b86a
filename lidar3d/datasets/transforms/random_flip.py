"""RandomFlip3D: mirror the scene across the x axis (y -> -y) and/or the y axis (x -> -x)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...registry import TRANSFORMS
from .sample_selection import SeededTransform


def flip_scene(sample: dict, axis: str) -> dict:
    """``axis='horizontal'``: y -> -y, yaw -> -yaw; ``'vertical'``: x -> -x, yaw -> pi - yaw."""
    col = 1 if axis == "horizontal" else 0
    pts = sample["points"].copy()
    pts[:, col] = -pts[:, col]
    sample["points"] = pts
    if "gt_boxes" in sample and len(sample["gt_boxes"]):
        b = sample["gt_boxes"].copy()
        b[:, col] = -b[:, col]
        b[:, 6] = -b[:, 6] if axis == "horizontal" else np.pi - b[:, 6]
        b[:, 6] = (b[:, 6] + np.pi) % (2 * np.pi) - np.pi
        if b.shape[1] >= 9:
            b[:, 7 + col] = -b[:, 7 + col]
        sample["gt_boxes"] = b
    if "gt_centers" in sample and len(sample["gt_centers"]):
        c = np.array(sample["gt_centers"], copy=True)
        c[:, col] = -c[:, col]
        sample["gt_centers"] = c
    return sample


@TRANSFORMS.register()
class RandomFlip3D(SeededTransform):
    """Flip with probability ``flip_ratio_bev_horizontal`` (y) and ``flip_ratio_bev_vertical`` (x)."""

    def __init__(self, flip_ratio_bev_horizontal: float = 0.5, flip_ratio_bev_vertical: float = 0.0,
                 seed: Optional[int] = None):
        super().__init__(seed)
        self.p_h, self.p_v = flip_ratio_bev_horizontal, flip_ratio_bev_vertical

    def __call__(self, sample: dict) -> dict:
        rng = self.rng(sample)
        h, v = rng.random() < self.p_h, rng.random() < self.p_v
        if h:
            sample = flip_scene(sample, "horizontal")
        if v:
            sample = flip_scene(sample, "vertical")
        sample.setdefault("meta", {})["aug_flip"] = (bool(h), bool(v))
        return sample
