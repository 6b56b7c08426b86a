"""Points per object: how many LiDAR points fall on each ground-truth box of a config's dataset, by class.

    python tools/benchmark.py box_points [--configs A.py,B.py] [--split val] [--samples 0]

An upper bound on what a detector can find: a box with a handful of points can hardly be placed to a
BEV IoU of 0.5, and a box's points are the labelled points of its instance (``pts_instance_mask``, as
the synthetic worlds produce it). Per class: boxes, median points and range, and the fraction of
boxes with fewer than 5, 10 and 20 points.
"""
from __future__ import annotations

import os
import sys
from typing import Dict, List

import numpy as np

from .common import config_datasets, markdown_table, write_section

CONFIGS = ["configs/centerpoint/centerpoint_voxelnet_sim3d_cpu.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py"]


def add_arguments(parser):
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated config paths")
    parser.add_argument("--split", default="val", choices=["train", "val", "test"])
    parser.add_argument("--samples", type=int, default=0, help="first N samples (0: all)")


def box_point_counts(dataset, samples: int = 0) -> Dict[str, List[tuple]]:
    """Class name -> ``(points, range_m)`` of every ground-truth box of the first ``samples`` samples."""
    names = list(dataset.CLASSES)
    out: Dict[str, List[tuple]] = {n: [] for n in names}
    n = len(dataset) if samples <= 0 else min(samples, len(dataset))
    for i in range(n):
        s = dataset.get_sample(i)
        if "pts_instance_mask" not in s:
            raise KeyError(f"box_points: sample {i} of {type(dataset).__name__} has no pts_instance_mask")
        mask, labels, boxes = s["pts_instance_mask"], s["gt_labels"], s["gt_boxes"]
        counts = np.bincount(mask[mask >= 0], minlength=len(labels))[:len(labels)]
        for label, count, r in zip(labels, counts, np.hypot(boxes[:, 0], boxes[:, 1])):
            out[names[int(label)]].append((int(count), float(r)))
    return out


def class_rows(config: str, counts: Dict[str, List[tuple]]) -> List[dict]:
    rows = []
    for name, items in counts.items():
        if not items:
            continue
        pts = np.array([c for c, _ in items])
        rows.append({"config": os.path.basename(config), "class": name, "boxes": len(pts),
                     "median points": float(np.median(pts)), "median range m": float(np.median([r for _, r in items])),
                     "< 5 points": float((pts < 5).mean()), "< 10 points": float((pts < 10).mean()),
                     "< 20 points": float((pts < 20).mean())})
    return rows


def run(args):
    rows = []
    for config, _, dataset in config_datasets(args.configs, args.split):
        rows += class_rows(config, box_point_counts(dataset, args.samples))
        print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"Ground-truth boxes of each config's {args.split} split "
                + (f"(first {args.samples} samples)" if args.samples > 0 else "(every sample)")
                + " by class: LiDAR points on the box (its instance's labelled points), range from the sensor, "
                "and the fraction of boxes with fewer than 5 / 10 / 20 points.\n\n" + markdown_table(rows))
        write_section("Points per object (tools/benchmarks/box_points.py)", body,
                      "python tools/benchmark.py box_points " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
