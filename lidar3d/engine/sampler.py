"""Samplers whose order is a pure function of (seed, epoch), split across ranks, resumable mid-epoch.

``TrainSampler`` shuffles with a generator seeded from (seed, epoch), pads the order to a multiple
of the world size (like ``DistributedSampler``) and gives rank ``r`` the indices ``r::world_size``,
so one process with batch ``B * world_size`` sees the same global batches as ``world_size``
processes with batch ``B``. ``skip(n)`` drops the first ``n`` indices of the epoch: resuming after
``k`` batches skips ``k * batch_size`` of them. It yields ``(epoch, index)`` pairs, which
:class:`~lidar3d.engine.seeded_dataset.SeededDataset` unpacks, so the epoch reaches the dataset even
in persistent worker processes.

``EvalSampler`` gives each rank one contiguous chunk, unpadded, so gathering results in rank order
restores the dataset order and no sample is counted twice.
"""
from __future__ import annotations

from typing import Iterator, Tuple

import torch
from torch.utils.data import Sampler


class TrainSampler(Sampler):
    def __init__(self, length: int, shuffle: bool = True, seed: int = 0, rank: int = 0, world_size: int = 1):
        if length <= 0:
            raise ValueError("the training dataset is empty")
        self.length, self.shuffle, self.seed = length, shuffle, seed
        self.rank, self.world_size = rank, world_size
        self.epoch = 0
        self._skip = 0
        self.per_rank = -(-length // world_size)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def skip(self, n: int) -> None:
        """Leave out the first ``n`` indices of this rank's order for the next iteration only."""
        self._skip = n

    def _order(self) -> torch.Tensor:
        if self.shuffle:
            g = torch.Generator()
            g.manual_seed(self.seed * 100003 + self.epoch)
            order = torch.randperm(self.length, generator=g)
        else:
            order = torch.arange(self.length)
        total = self.per_rank * self.world_size
        if total > self.length:
            order = torch.cat([order, order[: total - self.length]])
        return order[self.rank::self.world_size]

    def __iter__(self) -> Iterator[Tuple[int, int]]:
        order = self._order()[self._skip:]
        self._skip = 0
        return iter([(self.epoch, i) for i in order.tolist()])

    def __len__(self) -> int:
        return self.per_rank - self._skip


class EvalSampler(Sampler):
    def __init__(self, length: int, rank: int = 0, world_size: int = 1):
        chunk = -(-length // world_size)
        self.start = min(rank * chunk, length)
        self.stop = min(self.start + chunk, length)

    def __iter__(self) -> Iterator[int]:
        return iter(range(self.start, self.stop))

    def __len__(self) -> int:
        return self.stop - self.start
