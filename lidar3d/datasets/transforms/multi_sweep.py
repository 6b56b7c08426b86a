"""Multi-sweep accumulation: previous LiDAR sweeps moved into the keyframe's LiDAR frame, with time lag.

A sweep record (written by the nuScenes loader into ``meta['sweeps']``, newest first) holds
``data_path``, ``sensor2lidar_rotation [3, 3]``, ``sensor2lidar_translation [3]`` (the chained
sweep-lidar -> sweep-ego -> global -> key-ego -> key-lidar transform) and ``time_lag`` (seconds, >= 0).
The keyframe gets time lag 0; every point gets the lag of its sweep as a last channel.
"""
from __future__ import annotations

from typing import List, Sequence

import numpy as np

from ...registry import TRANSFORMS
from ..io.bin_reader import read_points_bin


def accumulate_sweeps(points: np.ndarray, sweeps: List[dict], num_sweeps: int, load_dim: int = 5,
                      use_dim: Sequence[int] = (0, 1, 2, 3), remove_close: float = 1.0) -> np.ndarray:
    """Keyframe ``points [N, len(use_dim)]`` + up to ``num_sweeps`` sweeps -> ``[N', len(use_dim) + 1]``.

    Sweep points within ``remove_close`` metres (xy) of their own sensor are dropped (the ego car's
    roof returns), as in the reference nuScenes pipelines.
    """
    use_dim = list(use_dim)
    out = [np.concatenate([points, np.zeros((len(points), 1), dtype=np.float32)], axis=1)]
    for sw in sweeps[:num_sweeps]:
        pts = read_points_bin(sw["data_path"], num_features=load_dim)[:, use_dim]
        if remove_close > 0:
            pts = pts[np.hypot(pts[:, 0], pts[:, 1]) >= remove_close]
        rot = np.asarray(sw["sensor2lidar_rotation"], dtype=np.float64)
        trans = np.asarray(sw["sensor2lidar_translation"], dtype=np.float64)
        xyz = pts[:, :3].astype(np.float64) @ rot.T + trans
        moved = np.concatenate([xyz.astype(np.float32), pts[:, 3:],
                                np.full((len(pts), 1), sw["time_lag"], dtype=np.float32)], axis=1)
        out.append(moved)
    return np.concatenate(out, axis=0)


@TRANSFORMS.register()
class LoadPointsFromMultiSweeps:
    """Pipeline version of :func:`accumulate_sweeps` reading ``sample['meta']['sweeps']``.

    Use it with a loader built with ``load_sweeps=0`` (the keyframe only) to control the number of
    sweeps from the pipeline, e.g. fewer at test time.
    """

    def __init__(self, sweeps_num: int = 9, load_dim: int = 5, use_dim: Sequence[int] = (0, 1, 2, 3),
                 remove_close: float = 1.0):
        self.sweeps_num, self.load_dim, self.use_dim, self.remove_close = sweeps_num, load_dim, use_dim, remove_close

    def __call__(self, sample: dict) -> dict:
        sweeps = sample.get("meta", {}).get("sweeps")
        if sweeps is None:
            raise KeyError("LoadPointsFromMultiSweeps: sample['meta'] has no 'sweeps' (use the nuScenes loader)")
        sample["points"] = accumulate_sweeps(sample["points"], sweeps, self.sweeps_num, self.load_dim,
                                             self.use_dim, self.remove_close)
        return sample
