"""PointShuffle: random permutation of the points (and their per-point masks)."""
from __future__ import annotations

from typing import Optional

from ...registry import TRANSFORMS
from .sample_selection import SeededTransform, select_points


@TRANSFORMS.register()
class PointShuffle(SeededTransform):
    """Permute points so that models cannot rely on the sensor's scan order."""

    def __init__(self, seed: Optional[int] = None):
        super().__init__(seed)

    def __call__(self, sample: dict) -> dict:
        return select_points(sample, self.rng(sample).permutation(len(sample["points"])))
