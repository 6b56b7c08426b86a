"""Evaluation time of the 2D-laser DistanceAP: the reference definition against the envelope variant.

    python tools/benchmark.py metric_speed [--frames 10000] [--dets 20] [--repeat 5]

Random frames (0-11 persons in a 20 m x 20 m square; each person detected with 0.3 m noise, the rest of
the frame's detections uniform clutter, so crowds and duplicates occur). The reference mode re-solves
each frame's maximum matching after every accepted detection by one augmenting-path step; the envelope
mode matches greedily. Time: ``process`` + ``evaluate`` at radii 0.3 and 0.5 m, median over the repeats.
"""
from __future__ import annotations

import os

import numpy as np

from benchmarks.common import machine_info, median_time, write_section


def add_arguments(p) -> None:
    p.add_argument("--frames", type=int, default=10000)
    p.add_argument("--dets", type=int, default=20, help="detections per frame")
    p.add_argument("--repeat", type=int, default=5)


def random_frames(n: int, dets: int, seed: int = 0):
    """``n`` frames of ground-truth centres (K, 2) and ``dets`` scored detections (dets, 2), metres."""
    rng = np.random.default_rng(seed)
    gts = [rng.uniform(-10, 10, (int(rng.integers(0, 12)), 2)) for _ in range(n)]
    det = [np.concatenate([g + rng.normal(0, 0.3, g.shape), rng.uniform(-10, 10, (max(dets - len(g), 0), 2))])[:dets]
           for g in gts]
    scores = [rng.uniform(0, 1, len(d)) for d in det]
    return det, scores, gts


def time_mode(mode: str, det, scores, gts, repeat: int):
    from lidar3d.evaluation.ap_2d import DistanceAP

    out = {}

    def once():
        m = DistanceAP(radii=(0.3, 0.5), ap_mode=mode)
        m.process([dict(centers=d, scores=s) for d, s in zip(det, scores)], dict(gt_centers=gts))
        out.update(m.evaluate())

    return median_time(once, repeat, warmup=0), out


def run(args) -> dict:
    load = os.getloadavg()[0]
    det, scores, gts = random_frames(args.frames, args.dets)
    rows, result = [], {}
    for mode in ("reference", "envelope"):
        sec, out = time_mode(mode, det, scores, gts, args.repeat)
        result[mode] = dict(seconds=sec, AP_0_5=out["AP_0.5"])
        rows.append(f"| {mode} | {args.frames} | {args.dets} | {sec:.2f} | {100 * out['AP_0.5']:.2f} |")
    if not args.no_write:
        info = machine_info()
        body = (f"{args.frames} random frames with {args.dets} detections each (0-11 persons per frame, clutter, "
                f"crowds); `process` + `evaluate` of `DistanceAP(radii=(0.3, 0.5))`, median of {args.repeat} runs, "
                f"{info['cores']} cores, load average {load:.1f} at the start. Target for the reference mode: under 5 s.\n\n"
                "| ap_mode | frames | detections / frame | seconds | AP_0.5 (%) |\n|---|---|---|---|---|\n"
                + "\n".join(rows) + "\n")
        cmd = f"python tools/benchmark.py metric_speed --frames {args.frames} --dets {args.dets} --repeat {args.repeat}"
        write_section("2D laser AP: evaluation time", body, cmd)
    return result
