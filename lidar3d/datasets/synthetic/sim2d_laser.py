"""Sim2DLaser: sequences of 2D laser scans of people walking in rooms and corridors, seen by a robot.

Each sequence is one random floor plan (:mod:`.indoor_layout`) with walkers, standing people and
conversation groups (:mod:`.crowd`), and a robot that stands or drives (:func:`.crowd.simulate_robot`).
Scans are exact ray casts (:mod:`.raycast2d`) on the preset's beam grid plus sensor noise
(:mod:`.scan_noise`). A no-return beam (nothing within ``max_range`` or a dropout) reads
``no_return_value``, by default ``max_range`` (29.96 m, the DROW N/A value).

Sample (docs/architecture.md): ``scans [T, P]`` float32 (the current scan and T-1 earlier ones, oldest first,
``scan_stride`` steps apart), ``scan_angles [P]`` float32 radians (CCW, 0 = forward, +y left),
``gt_centers [M, 2]`` float32 person centres in the current scan's sensor frame (metres), and ``meta``
with per-person ``visible`` (at least ``min_points`` returns within ``visible_radius`` of the centre,
the thesis's criterion), ``num_points``, ``person_ids``, ``walking``, the sensor poses ``odom [T, 3]``
(x, y, yaw in the sequence's world frame, for ego-motion compensation), ``seq_id``, ``frame_id``.
"""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from ...registry import DATASETS
from ..base import BaseDataset
from .crowd import simulate_crowd, simulate_robot
from .indoor_layout import make_indoor_layout
from .laser2d_presets import beam_angles, laser2d_preset
from .lru import LRUCache, SampleCache
from .raycast2d import cast_rays_2d
from .scan_noise import apply_scan_noise
from .seeding import scene_rng, split_code

HISTORY_STEPS = 40  # simulated steps before frame 0, so early frames have history and walkers are under way
LABEL_FILTERS = ("visible", "in_fov")


@DATASETS.register()
class Sim2DLaser(BaseDataset):
    """Seeded 2D laser sequences (see module docstring).

    Args:
        preset: 'drow' (450 beams, 224.5°) or 'jrdb' (1091 beams, 360°); keys of the preset can be
            overridden with ``sensor=dict(range_noise=..., dropout_prob=..., max_range=...)``.
        split: 'train' | 'val' | 'test'; scenes of different splits come from disjoint seeds.
        num_samples: dataset length (labelled frames).
        seq_len: frames per sequence; consecutive samples of one sequence are temporally coherent.
        label_every: only every k-th frame of a sequence is a sample (DROW labels every 5th).
        num_scans, scan_stride: T scans per sample, ``scan_stride`` frames apart (DR-SPAAM: 10, 1).
        label_filter: 'visible' keeps persons with >= ``min_points`` returns within ``visible_radius``;
            'in_fov' keeps every person inside the field of view and range (``meta['visible']`` tells).
        walking, standing, groups: inclusive (min, max) counts per sequence.
        robot_moving_prob: probability that the robot drives during a sequence.
        no_return_value: range written for no-return beams (default: ``max_range``).
        cache_size: simulated sequences kept in memory (about 60 kB each; 8x as many scans are kept).
            With shuffled training every sequence is revisited, so keep it >= the number of sequences.
        cache_samples: keep every generated sample in memory (returned as copies).
    """

    CLASSES = ("person",)

    def __init__(self, preset: str = "drow", split: str = "train", num_samples: int = 1000, seed: int = 0,
                 seq_len: int = 100, label_every: int = 1, num_scans: int = 1, scan_stride: int = 1,
                 label_filter: str = "visible", min_points: int = 5, visible_radius: float = 0.5,
                 walking: Tuple[int, int] = (1, 10), standing: Tuple[int, int] = (0, 4),
                 groups: Tuple[int, int] = (0, 2), robot_moving_prob: float = 0.5,
                 layout_kinds: Optional[Sequence[str]] = None, sensor: Optional[Dict[str, Any]] = None,
                 no_return_value: Optional[float] = None, cache_size: int = 256,
                 cache_samples: bool = False, pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self._sample_cache = SampleCache(cache_samples)
        split_code(split)
        if label_filter not in LABEL_FILTERS:
            raise ValueError(f"Sim2DLaser: label_filter must be one of {LABEL_FILTERS}, got {label_filter!r}")
        for name, v in dict(num_samples=num_samples, seq_len=seq_len, label_every=label_every,
                            num_scans=num_scans, scan_stride=scan_stride).items():
            if int(v) < 1:
                raise ValueError(f"Sim2DLaser: {name} must be >= 1, got {v}")
        if label_every > seq_len:
            raise ValueError(f"Sim2DLaser: label_every={label_every} exceeds seq_len={seq_len}")
        self.preset_name = preset
        self.sensor = laser2d_preset(preset)
        for k, v in (sensor or {}).items():
            if k not in self.sensor:
                raise KeyError(f"Sim2DLaser: unknown sensor key {k!r}; known: {sorted(self.sensor)}")
            self.sensor[k] = v
        self.split, self.seed = split, int(seed)
        self.num_samples, self.seq_len, self.label_every = int(num_samples), int(seq_len), int(label_every)
        self.num_scans, self.scan_stride = int(num_scans), int(scan_stride)
        self.label_filter, self.min_points, self.visible_radius = label_filter, int(min_points), float(visible_radius)
        self.counts = dict(walking=tuple(walking), standing=tuple(standing), groups=tuple(groups))
        self.robot_moving_prob = float(robot_moving_prob)
        self.layout_kinds = tuple(layout_kinds) if layout_kinds else None
        self.no_return_value = self.sensor["max_range"] if no_return_value is None else float(no_return_value)
        self.dt = 1.0 / self.sensor["rate_hz"]
        self.scan_angles = beam_angles(self.sensor["num_beams"], self.sensor["fov_deg"])
        self.samples_per_seq = self.seq_len // self.label_every
        self._scenes = LRUCache(cache_size)
        self._scans = LRUCache(8 * cache_size)

    def __len__(self) -> int:
        return self.num_samples

    # ------------------------------------------------------------------ world
    def locate(self, index: int) -> Tuple[int, int]:
        """(sequence index, frame index) of sample ``index``."""
        if not 0 <= index < self.num_samples:
            raise IndexError(f"Sim2DLaser index {index} out of range [0, {self.num_samples})")
        seq, k = divmod(int(index), self.samples_per_seq)
        return seq, k * self.label_every

    def scene(self, seq: int) -> Dict[str, Any]:
        """The simulated sequence ``seq``: layout, robot poses [S, 3], crowd track (cached)."""
        return self._scenes.get(seq, lambda: self._make_scene(seq))

    def _make_scene(self, seq: int) -> Dict[str, Any]:
        rng = scene_rng(self.seed, self.split, seq)
        kind = str(rng.choice(self.layout_kinds)) if self.layout_kinds else None
        layout = make_indoor_layout(rng, kind)
        steps = HISTORY_STEPS + self.seq_len
        robot = simulate_robot(rng, layout, steps, self.dt, self.robot_moving_prob)
        c = self.counts
        crowd = simulate_crowd(rng, layout, steps, self.dt,
                               num_walking=int(rng.integers(c["walking"][0], c["walking"][1] + 1)),
                               num_standing=int(rng.integers(c["standing"][0], c["standing"][1] + 1)),
                               num_groups=int(rng.integers(c["groups"][0], c["groups"][1] + 1)),
                               robot_xy=robot[:, :2])
        return dict(layout=layout, robot=robot, crowd=crowd)

    def ideal_ranges(self, seq: int, step: int) -> Tuple[np.ndarray, np.ndarray]:
        """Noise-free ranges [P] (inf = no hit) and hit ids at simulation ``step`` of sequence ``seq``.

        Hit ids: -1 none, ``0..2N-1`` leg ``i`` of person ``i // 2``, then static circles, then segments.
        """
        sc = self.scene(seq)
        layout, pose = sc["layout"], sc["robot"][step]
        legs = sc["crowd"].legs(step).reshape(-1, 3)
        circles = np.concatenate([legs, layout.circles], axis=0)
        return cast_rays_2d(pose[:2], pose[2] + self.scan_angles.astype(np.float64), circles, layout.segments)

    def scan(self, seq: int, step: int) -> np.ndarray:
        """The noisy scan [P] float32 at ``step``; its noise depends only on (scene, step)."""
        def make():
            ranges, _ = self.ideal_ranges(seq, step)
            rng = scene_rng(self.seed, self.split, seq, 1, step)
            s = self.sensor
            return apply_scan_noise(ranges, rng, range_noise=s["range_noise"], dropout_prob=s["dropout_prob"],
                                    mixed_pixel_prob=s["mixed_pixel_prob"], max_range=s["max_range"],
                                    min_range=s["min_range"], no_return_value=self.no_return_value)
        return self._scans.get((seq, step), make)

    # ---------------------------------------------------------------- samples
    def get_sample(self, index: int) -> Dict[str, Any]:
        return self._sample_cache.get(int(index), lambda: self._generate(int(index)))

    def _generate(self, index: int) -> Dict[str, Any]:
        seq, frame = self.locate(index)
        step = HISTORY_STEPS + frame
        steps = np.maximum(step - self.scan_stride * np.arange(self.num_scans)[::-1], 0)
        scans = np.stack([self.scan(seq, int(s)) for s in steps])
        sc = self.scene(seq)
        pose = sc["robot"][step]
        crowd = sc["crowd"]
        centers = _to_sensor(crowd.centers[step].astype(np.float64), pose)         # [N, 2]
        rng_c = np.hypot(centers[:, 0], centers[:, 1])
        ang_c = np.arctan2(centers[:, 1], centers[:, 0])
        half_fov = np.deg2rad(self.sensor["fov_deg"]) / 2
        in_fov = (rng_c < self.sensor["max_range"]) & (np.abs(ang_c) <= half_fov + 1e-6)
        num_points = count_points_near(scans[-1], self.scan_angles, centers, self.visible_radius,
                                       self.no_return_value)
        visible = num_points >= self.min_points
        keep = in_fov & visible if self.label_filter == "visible" else in_fov
        meta = dict(dataset="Sim2DLaser", preset=self.preset_name, split=self.split, seq_id=seq,
                    frame_id=frame, sample_idx=int(index), visible=visible[keep], num_points=num_points[keep],
                    person_ids=np.nonzero(keep)[0], walking=crowd.walking[keep],
                    odom=sc["robot"][steps].astype(np.float32), dt=self.dt, scan_stride=self.scan_stride,
                    sensor_height=self.sensor["height"], max_range=self.sensor["max_range"],
                    no_return_value=self.no_return_value, layout=sc["layout"].kind)
        return dict(scans=scans, scan_angles=self.scan_angles.copy(),
                    gt_centers=centers[keep].astype(np.float32), meta=meta)


def _to_sensor(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points [N, 2] into the sensor frame of ``pose`` (x, y, yaw)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = xy - pose[None, :2]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=-1)


def scan_to_points(scan: np.ndarray, angles: np.ndarray, no_return_value: Optional[float] = None) -> np.ndarray:
    """Cartesian points [P', 2] of a scan [P] (beams equal to ``no_return_value`` dropped)."""
    valid = np.ones(len(scan), bool) if no_return_value is None else ~np.isclose(scan, no_return_value)
    r, a = scan[valid].astype(np.float64), angles[valid].astype(np.float64)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def count_points_near(scan: np.ndarray, angles: np.ndarray, centers: np.ndarray, radius: float,
                      no_return_value: Optional[float]) -> np.ndarray:
    """Number of scan points within ``radius`` of each centre [M, 2] -> int64 [M]."""
    if len(centers) == 0:
        return np.zeros(0, dtype=np.int64)
    pts = scan_to_points(scan, angles, no_return_value)
    d2 = ((centers[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
    return (d2 <= radius * radius).sum(1).astype(np.int64)
