"""Scene seeds: every (seed, split, scene index) maps to its own integer, disjoint across splits.

``scene_seed = ((seed * 3 + split_code) << 32) + scene_index``: injective for scene_index < 2**32, so
train, val and test (and different base seeds) never generate the same scene.
"""
from __future__ import annotations

import numpy as np

SPLITS = ("train", "val", "test")


def split_code(split: str) -> int:
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; use one of {SPLITS}")
    return SPLITS.index(split)


def scene_seed(seed: int, split: str, index: int) -> int:
    """Integer seed of scene ``index`` of ``split`` for base ``seed`` (non-negative ints)."""
    if seed < 0 or index < 0 or index >= 2 ** 32:
        raise ValueError(f"seed and scene index must be non-negative (index < 2**32), got {seed}, {index}")
    return ((int(seed) * 3 + split_code(split)) << 32) + int(index)


def scene_rng(seed: int, split: str, index: int, *stream: int) -> np.random.Generator:
    """A generator for scene ``index``; extra ``stream`` ints give independent sub-streams
    (e.g. the noise of time step ``t``) that do not depend on the order samples are drawn in."""
    return np.random.default_rng([scene_seed(seed, split, index), *stream])
