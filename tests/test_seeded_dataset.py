"""Seeded transforms under the runner's SeededDataset draw per (seed, index, epoch): the same sample
whatever was loaded before it (a resume, a fresh DataLoader worker), and a new draw each epoch."""
import copy

import numpy as np

from lidar3d.datasets.base import BaseDataset
from lidar3d.engine.seeded_dataset import SeededDataset


class _Points(BaseDataset):
    def __len__(self):
        return 4

    def get_sample(self, index):
        return dict(points=np.arange(60, dtype=np.float32).reshape(20, 3) + index)


def _seeded():
    pipeline = [dict(type="GlobalRotScaleTrans", rot_range=[-3.1, 3.1], scale_ratio_range=[0.9, 1.1], seed=0),
                dict(type="PointShuffle", seed=0)]
    return SeededDataset(_Points(pipeline=pipeline), seed=3)


def test_a_sample_does_not_depend_on_what_was_loaded_before():
    warm = _seeded()
    for epoch in range(3):                        # an uninterrupted run: every index once per epoch
        for i in range(4):
            last = warm[(epoch, i)]
    fresh = _seeded()                             # a resumed run, or a new worker, starts here
    np.testing.assert_array_equal(fresh[(2, 3)]["points"], last["points"])
    # a copy of the dataset (what a DataLoader worker gets) gives the same draw
    np.testing.assert_array_equal(copy.deepcopy(fresh)[(1, 2)]["points"], _seeded()[(1, 2)]["points"])


def test_each_epoch_draws_a_new_augmentation():
    ds = _seeded()
    a, b = ds[(0, 1)]["points"], ds[(1, 1)]["points"]
    assert a.shape == b.shape and not np.allclose(a, b)
    assert ds[(1, 1)]["points"].tolist() == b.tolist()   # and the same one again for the same epoch
