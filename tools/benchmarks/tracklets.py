"""Tracklets of a trained DR-SPAAM streamed over one Sim2DLaser test sequence (docs/img/lidar2d_tracklets.png).

    python tools/benchmark.py tracklets [--config configs/lidar2d/dr_spaam_rt_sim2d.py]
        [--checkpoint work_dirs/zoo/dr_spaam_rt_sim2d_s0/iter_600.pth] [--scans 150] [--out PNG]

The detector (``lidar3d.apis.Detector``) reads the scans of the first test sequence in which the robot
stands still, one at a time as on a robot; ``TrackletBuilder`` links the detections through SPAAM's
attention (thesis 4.4.5). The PNG shows the scan points, the ground-truth centres of the persons in view (at
least the dataset's minimum of laser points near them) in every frame (green squares) and the tracklets of at least 5 detections with mean score >= 0.35, coloured by time.
"""
from __future__ import annotations

import os

import numpy as np

from benchmarks.common import REPO


def add_arguments(p) -> None:
    p.add_argument("--config", default="configs/lidar2d/dr_spaam_rt_sim2d.py")
    p.add_argument("--checkpoint", default="work_dirs/zoo/dr_spaam_rt_sim2d_s0/iter_600.pth")
    p.add_argument("--scans", type=int, default=150)
    p.add_argument("--out", default="docs/img/lidar2d_tracklets.png")


def standing_sequence(ds) -> int:
    """Index of the first sequence whose robot stands (moves less than 5 cm: localisation wobble only)."""
    for seq in range(max(1, len(ds) // ds.samples_per_seq)):
        robot = ds.scene(seq)["robot"]
        if np.abs(robot[:, :2] - robot[:1, :2]).max() < 0.05:
            return seq
    raise SystemExit("tracklets: no test sequence with a standing robot")


def run(args) -> dict:
    from lidar3d.apis import Detector
    from lidar3d.config import Config
    from lidar3d.datasets.synthetic.sim2d_laser import _to_sensor, count_points_near
    from lidar3d.models.lidar2d.tracklets import TrackletBuilder, plot_tracklets
    from lidar3d.registry import DATASETS, build

    cfg = Config.fromfile(os.path.join(REPO, args.config))
    data = dict(cfg.test_dataloader.dataset)
    data.update(seq_len=max(int(data.get("seq_len", 100)), args.scans))
    ds = build(data, DATASETS)
    seq = standing_sequence(ds)
    ckpt = os.path.join(REPO, args.checkpoint)
    if not os.path.exists(ckpt):
        raise SystemExit(f"tracklets: no checkpoint {ckpt}; train it with "
                         "python tools/benchmark.py zoo --families sim2d --rows rt --seeds 0")
    det = Detector.from_config(cfg, ckpt, scan_angles=ds.scan_angles)
    sc = ds.scene(seq)
    first = len(sc["robot"]) - ds.seq_len
    builder, points, gts, n_det = TrackletBuilder(), [], [], 0
    for step in range(first, first + args.scans):
        ranges = ds.scan(seq, step)
        centers, scores = det(ranges)
        builder.update(centers, scores, det.last)
        n_det += len(centers)
        ok = np.isfinite(ranges) & (ranges > 0) & (ranges < det.model.max_range)
        points.append(np.stack([ranges * np.cos(ds.scan_angles), ranges * np.sin(ds.scan_angles)], -1)[ok])
        gt = _to_sensor(sc["crowd"].centers[step].astype(np.float64), sc["robot"][step])
        in_fov = (np.hypot(gt[:, 0], gt[:, 1]) < ds.sensor["max_range"]) & (
            np.abs(np.arctan2(gt[:, 1], gt[:, 0])) <= np.deg2rad(ds.sensor["fov_deg"]) / 2)
        seen = count_points_near(ranges, ds.scan_angles, gt, ds.visible_radius, ds.no_return_value) >= ds.min_points
        gts.append(gt[in_fov & seen])
    tracks = builder.tracklets(min_length=5, min_confidence=0.35)
    pts = np.concatenate(points)
    out = os.path.join(REPO, args.out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    plot_tracklets(tracks, out, points=pts[:: max(1, len(pts) // 50000)], gt_centers=np.concatenate(gts),
                   title=f"{os.path.basename(args.config)}: {len(tracks)} tracklets over {args.scans} scans "
                         f"(test sequence {seq})")
    return dict(sequence=seq, scans=args.scans, detections=n_det, tracklets=len(tracks), png=os.path.relpath(out, REPO))
