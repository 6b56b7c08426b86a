"""The tracklets figure picks a sequence with a standing robot, and says so when there is none."""
import os
import sys

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
from benchmarks import tracklets  # noqa: E402

sys.path.pop(0)


def test_standing_sequence_is_one_where_the_robot_stands():
    from lidar3d.datasets.synthetic.sim2d_laser import Sim2DLaser

    ds = Sim2DLaser(split="test", num_samples=40, seq_len=20, label_every=5, robot_moving_prob=0.5, seed=0)
    seq = tracklets.standing_sequence(ds)
    robot = ds.scene(seq)["robot"]
    assert np.abs(robot[:, :2] - robot[:1, :2]).max() < 0.05
    for earlier in range(seq):
        moved = ds.scene(earlier)["robot"]
        assert np.abs(moved[:, :2] - moved[:1, :2]).max() >= 0.05


def test_no_standing_sequence_is_an_error():
    from lidar3d.datasets.synthetic.sim2d_laser import Sim2DLaser

    ds = Sim2DLaser(split="test", num_samples=8, seq_len=20, label_every=5, robot_moving_prob=1.0, seed=0)
    with pytest.raises(SystemExit, match="standing robot"):
        tracklets.standing_sequence(ds)
