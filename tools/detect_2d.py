#!/usr/bin/env python
"""Run the streaming 2D-laser person detector over a sequence of scans on disk.

    python tools/detect_2d.py CONFIG CKPT SCANS [--sensor drow|jrdb | --fov-deg F | --angles A.npy]
                              [--out dets.jsonl] [--png-dir frames/] [--tracklets tracks.png]
                              [--backend torch|onnxruntime] [--score-thresh 0.3]

SCANS is one of:
  * a DROW ``.csv`` (one scan per line: sequence number, timestamp, then the ranges),
  * a ``.npy`` array ``[T, P]`` of ranges (metres) or a ``.npz`` with ``scans`` (and ``scan_angles``),
  * a folder of per-scan ``.txt`` files (whitespace-separated ranges, JRDB ``lasers/<seq>/``), read in
    name order.
Ranges that are NaN, inf, 0 or beyond the model's max range are treated as "no return". The angular
grid is ``--angles`` (radians), ``--fov-deg`` (evenly spread over the scan's beams), a sensor preset,
or the ``scan_angles`` stored in an ``.npz``. Each output line is a JSON object
``{"frame": i, "stamp": t, "centers": [[x, y], ...], "scores": [...]}`` in the sensor frame (metres).
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils import strict_json  # noqa: E402

SENSORS = dict(drow=(450, 224.5), jrdb=(1091, 360.0))


def read_scans(path):
    """``(scans [T, P] float32, stamps [T] or None, angles [P] or None)`` from one of the formats above."""
    if os.path.isdir(path):
        names = sorted(f for f in os.listdir(path) if f.endswith(".txt"))
        if not names:
            raise SystemExit(f"{path}: no .txt scans in this folder")
        rows = []
        for line_no, name in enumerate(names):
            vals = np.loadtxt(os.path.join(path, name), dtype=np.float32, ndmin=1)
            if rows and vals.size != rows[0].size:
                raise SystemExit(f"{os.path.join(path, name)}: {vals.size} ranges, the first scan has {rows[0].size}")
            rows.append(vals)
        return np.stack(rows), None, None
    if path.endswith(".npy"):
        scans = np.load(path)
        return np.atleast_2d(scans).astype(np.float32), None, None
    if path.endswith(".npz"):
        data = np.load(path)
        if "scans" not in data:
            raise SystemExit(f"{path}: an .npz needs an array 'scans' [T, P] (has {list(data)})")
        return np.atleast_2d(data["scans"]).astype(np.float32), None, data["scan_angles"] if "scan_angles" in data else None
    if path.endswith(".csv"):
        rows, stamps = [], []
        with open(path) as f:
            for line_no, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    vals = [float(v) for v in line.split(",")]
                except ValueError:
                    raise SystemExit(f"{path}:{line_no}: not a comma-separated list of numbers") from None
                if len(vals) < 3 or (rows and len(vals) - 2 != rows[0].size):
                    raise SystemExit(f"{path}:{line_no}: expected sequence number, timestamp and "
                                     f"{rows[0].size if rows else 'the'} ranges, got {len(vals)} values")
                stamps.append(vals[1])
                rows.append(np.asarray(vals[2:], dtype=np.float32))
        if not rows:
            raise SystemExit(f"{path}: no scans")
        return np.stack(rows), np.asarray(stamps), None
    raise SystemExit(f"{path}: unknown scan format (use .csv, .npy, .npz or a folder of .txt)")


def scan_grid(num_beams, args, stored):
    if args.angles:
        angles = np.load(args.angles).astype(np.float32).reshape(-1)
    elif args.fov_deg:
        half = math.radians(args.fov_deg) / 2
        angles = np.linspace(-half, half, num_beams, endpoint=args.fov_deg < 360).astype(np.float32)
        if args.fov_deg >= 360:
            angles = (np.arange(num_beams) * 2 * math.pi / num_beams - math.pi).astype(np.float32)
    elif stored is not None:
        angles = np.asarray(stored, dtype=np.float32)
    else:
        beams, fov = SENSORS[args.sensor]
        if beams != num_beams:
            raise SystemExit(f"the scans have {num_beams} beams but sensor '{args.sensor}' has {beams}; "
                             f"pass --fov-deg or --angles")
        half = math.radians(fov) / 2
        angles = np.linspace(-half, half, num_beams).astype(np.float32) if fov < 360 else \
            np.linspace(-math.pi, math.pi, num_beams).astype(np.float32)
    if angles.size != num_beams:
        raise SystemExit(f"the angular grid has {angles.size} beams but the scans have {num_beams}")
    return angles


def save_frame_png(path, ranges, angles, centers, scores, thresh, max_range):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = np.isfinite(ranges) & (ranges > 0) & (ranges < max_range)
    xy = np.stack([ranges * np.cos(angles), ranges * np.sin(angles)], 1)[ok]
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.scatter(xy[:, 0], xy[:, 1], s=1, c="tab:blue")
    keep = scores >= thresh
    ax.scatter(centers[keep, 0], centers[keep, 1], s=60, facecolors="none", edgecolors="red")
    for c, s in zip(centers[keep], scores[keep]):
        ax.annotate(f"{s:.2f}", c, fontsize=6, color="red")
    ax.scatter([0], [0], marker="^", c="k")
    ax.set_aspect("equal")
    ax.set_xlim(-10, 10)
    ax.set_ylim(-10, 10)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config")
    p.add_argument("checkpoint", help="model weights (a runner checkpoint or a bare state dict); 'none' for random")
    p.add_argument("scans")
    p.add_argument("--sensor", choices=sorted(SENSORS), default="drow")
    p.add_argument("--fov-deg", type=float)
    p.add_argument("--angles", help=".npy with the beam angles in radians")
    p.add_argument("--out", default="detections.jsonl")
    p.add_argument("--png-dir", help="write one BEV PNG per scan here")
    p.add_argument("--png-thresh", type=float, default=0.5, help="score above which detections are drawn")
    p.add_argument("--tracklets", help="write a tracklet plot (PNG) of the whole sequence here")
    p.add_argument("--backend", choices=("torch", "onnxruntime"), default="torch")
    p.add_argument("--score-thresh", type=float, help="override the post-processing score threshold")
    p.add_argument("--device", default=None)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args(argv)

    import torch
    from lidar3d.apis import Detector
    from lidar3d.models.lidar2d.tracklets import TrackletBuilder, plot_tracklets

    torch.set_num_threads(args.threads)
    scans, stamps, stored_angles = read_scans(args.scans)
    angles = scan_grid(scans.shape[1], args, stored_angles)
    ckpt = None if args.checkpoint.lower() == "none" else args.checkpoint
    det = Detector.from_config(args.config, ckpt, scan_angles=angles, device=args.device, backend=args.backend,
                               score_thresh=args.score_thresh)
    if args.png_dir:
        os.makedirs(args.png_dir, exist_ok=True)
    builder = TrackletBuilder() if args.tracklets else None
    total = 0.0
    with open(args.out, "w") as out:
        for i, ranges in enumerate(scans):
            centers, scores = det(ranges)
            total += det.timings["total"]
            rec = dict(frame=i, stamp=None if stamps is None else float(stamps[i]),
                       centers=np.round(centers, 4).tolist(), scores=np.round(scores, 4).tolist())
            out.write(strict_json.dumps(rec) + "\n")
            if args.png_dir:
                save_frame_png(os.path.join(args.png_dir, f"{i:06d}.png"), ranges, angles, centers, scores,
                               args.png_thresh, det.model.max_range)
            if builder is not None:
                builder.update(centers, scores, det.last)
    if builder is not None:
        tracks = builder.tracklets(min_length=5, min_confidence=0.35)
        ok = np.isfinite(scans) & (scans > 0) & (scans < det.model.max_range)
        pts = np.stack([scans * np.cos(angles), scans * np.sin(angles)], -1)[ok]
        plot_tracklets(tracks, args.tracklets, points=pts[:: max(1, len(pts) // 50000)])
        print(f"{len(tracks)} tracklets -> {args.tracklets}")
    print(f"{len(scans)} scans, {total / max(len(scans), 1) * 1e3:.1f} ms per scan -> {args.out}")


if __name__ == "__main__":
    main()
