"""Range filters: keep points / boxes inside ``point_cloud_range = [x0, y0, z0, x1, y1, z1]`` (metres)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ...registry import TRANSFORMS
from .sample_selection import select_boxes, select_points


@TRANSFORMS.register()
class PointsRangeFilter:
    """Drop points outside the axis-aligned range (per-point masks follow). An empty result raises."""

    def __init__(self, point_cloud_range: Sequence[float]):
        if len(point_cloud_range) != 6:
            raise ValueError(f"PointsRangeFilter: point_cloud_range needs 6 values, got {point_cloud_range}")
        self.range = np.asarray(point_cloud_range, dtype=np.float32)

    def __call__(self, sample: dict) -> dict:
        xyz = sample["points"][:, :3]
        keep = ((xyz >= self.range[:3]) & (xyz < self.range[3:])).all(axis=1)
        if not keep.any():
            raise ValueError(f"PointsRangeFilter: no point of frame {sample.get('meta', {}).get('frame_id')} "
                             f"inside {self.range.tolist()}")
        return select_points(sample, keep)


@TRANSFORMS.register()
class ObjectRangeFilter:
    """Drop GT boxes whose centre lies outside the BEV part ``[x0, y0, x1, y1]`` of the range."""

    def __init__(self, point_cloud_range: Sequence[float]):
        self.range = np.asarray(point_cloud_range, dtype=np.float32)

    def __call__(self, sample: dict) -> dict:
        if "gt_boxes" not in sample:
            return sample
        c = sample["gt_boxes"][:, :2]
        keep = (c[:, 0] >= self.range[0]) & (c[:, 0] < self.range[3]) & (c[:, 1] >= self.range[1]) & \
               (c[:, 1] < self.range[4])
        return select_boxes(sample, keep)
