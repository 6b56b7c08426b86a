"""Seeded randomness for transforms: the same seed gives the same augmentation sequence.

A transform built with ``seed=s`` draws from ``numpy.random.default_rng([s, index, epoch])`` where
``index`` is the sample's dataset index (``meta['index']``) and ``epoch`` the training epoch
(``meta['epoch']``, stamped by the runner's dataset wrapper). So a run is reproducible under a seed,
each epoch differs from the last, and the result depends neither on which DataLoader worker handles
a sample nor on whether the run was resumed. Outside a runner (no ``meta['epoch']``) ``epoch`` is the
number of times this transform instance has seen that index. ``seed=None`` draws fresh entropy (not
reproducible).
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np


class SeededTransform:
    """Base class for random transforms; subclasses call ``self.rng(sample)`` once per sample."""

    def __init__(self, seed: Optional[int] = None):
        self.seed = seed
        self._calls: Dict[int, int] = {}

    def rng(self, sample: dict) -> np.random.Generator:
        if self.seed is None:
            return np.random.default_rng()
        meta = sample.get("meta", {})
        index = int(meta.get("index", -1)) + 1
        if "epoch" in meta:
            return np.random.default_rng([int(self.seed), index, int(meta["epoch"])])
        call = self._calls.get(index, 0)
        self._calls[index] = call + 1
        return np.random.default_rng([int(self.seed), index, call])


POINTWISE_KEYS = ("pts_semantic_mask", "pts_instance_mask")
BOX_ALIGNED_KEYS = ("gt_labels", "gt_names", "gt_num_points")


def select_points(sample: dict, keep: np.ndarray) -> dict:
    """Index ``points`` and every per-point mask with ``keep`` (bool mask or index array)."""
    sample["points"] = sample["points"][keep]
    for k in POINTWISE_KEYS:
        if k in sample:
            sample[k] = sample[k][keep]
    return sample


def select_boxes(sample: dict, keep: np.ndarray) -> dict:
    """Index ``gt_boxes`` and the arrays aligned with it (labels, names, point counts)."""
    if "gt_boxes" in sample:
        sample["gt_boxes"] = sample["gt_boxes"][keep]
    for k in BOX_ALIGNED_KEYS:
        if k in sample:
            sample[k] = np.asarray(sample[k])[keep]
    return sample
