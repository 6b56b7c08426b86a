"""RandomRoomCrop: a random square xy window of an indoor room (fits big scenes in memory)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...registry import TRANSFORMS
from .sample_selection import SeededTransform, select_boxes, select_points


@TRANSFORMS.register()
class RandomRoomCrop(SeededTransform):
    """Keep the points in a ``crop_size`` x ``crop_size`` metre window centred on a random point.

    Retries up to ``max_tries`` times for a window with at least ``min_points`` points (else keeps the
    best). Boxes whose centre leaves the window are dropped; per-point masks follow the points.
    """

    def __init__(self, crop_size: float = 3.0, min_points: int = 1000, max_tries: int = 10,
                 seed: Optional[int] = None):
        super().__init__(seed)
        self.half, self.min_points, self.max_tries = crop_size / 2.0, min_points, max_tries

    def __call__(self, sample: dict) -> dict:
        rng = self.rng(sample)
        xy = sample["points"][:, :2]
        best, best_n = None, -1
        for _ in range(self.max_tries):     # retries, not a loop over points
            centre = xy[rng.integers(len(xy))]
            keep = (np.abs(xy - centre) <= self.half).all(axis=1)
            n = int(keep.sum())
            if n > best_n:
                best, best_n, best_centre = keep, n, centre
            if n >= self.min_points:
                break
        sample = select_points(sample, best)
        if "gt_boxes" in sample and len(sample["gt_boxes"]):
            inside = (np.abs(sample["gt_boxes"][:, :2] - best_centre) <= self.half).all(axis=1)
            sample = select_boxes(sample, inside)
        return sample
