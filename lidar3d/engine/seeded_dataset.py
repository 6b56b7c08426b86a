"""A dataset wrapper that makes every sample's random augmentation depend on (seed, epoch, index) only.

Around each ``__getitem__`` it seeds python ``random``, numpy and torch's CPU generator from
:func:`~lidar3d.engine.seeding.sample_seed` and restores the caller's RNG states afterwards. Random
transforms therefore give the same sample whether it is loaded in the main process or a worker, in
an uninterrupted run or after a resume that skipped part of the epoch.
"""
from __future__ import annotations

import random

import numpy as np
import torch
from torch.utils.data import Dataset

from .seeding import sample_seed


class SeededDataset(Dataset):
    def __init__(self, dataset: Dataset, seed: int):
        self.dataset = dataset
        self.seed = seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.dataset)

    def __getattr__(self, name):
        if name == "dataset":
            raise AttributeError(name)
        return getattr(self.dataset, name)

    def __getitem__(self, key):
        """``key`` is an index or an ``(epoch, index)`` pair (from :class:`TrainSampler`)."""
        epoch, index = key if isinstance(key, tuple) else (self.epoch, key)
        s = sample_seed(self.seed, int(epoch), int(index))
        py, npy, th = random.getstate(), np.random.get_state(), torch.get_rng_state()
        try:
            random.seed(s)
            np.random.seed(s)
            torch.random.default_generator.manual_seed(s)  # CPU only: CUDA streams stay untouched
            if hasattr(self.dataset, "epoch"):
                self.dataset.epoch = int(epoch)            # seeded transforms read it from meta['epoch']
            return self.dataset[index]
        finally:
            random.setstate(py)
            np.random.set_state(npy)
            torch.set_rng_state(th)
