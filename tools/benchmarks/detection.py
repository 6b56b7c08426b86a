"""End-to-end detection latency per frame (batch 1): voxelisation / sampling, network, decoding, NMS.

Cases (real scans where ../shared/data has them, otherwise a same-sized synthetic stand-in):
  * CenterPoint (KITTI config) on KITTI frame 000000 (~120k points), with and without GHA;
  * CenterPoint (JRDB fine-grid config) on the JRDB frame (upper + lower Velodyne, ~36k points);
  * 3DETR (ScanNet config) on a SimRooms room of 40k points, with and without point GHA.

    python tools/benchmark.py detection [--threads 2] [--repeat 3] [--cases kitti,jrdb,scannet] [--device cpu]
"""
from __future__ import annotations

import os
from typing import Dict, List

import numpy as np
import torch

from .common import REPO, markdown_table, median_time, write_section

SHARED = os.path.normpath(os.path.join(REPO, "..", "shared", "data"))

CASES = {
    "kitti": [("CenterPoint", "configs/centerpoint/centerpoint_voxelnet_kitti.py"),
              ("CenterPoint + GHA", "configs/centerpoint/centerpoint_voxelnet_kitti_gha.py")],
    "jrdb": [("CenterPoint", "configs/centerpoint/centerpoint_voxelnet_jrdb.py"),
             ("CenterPoint + GHA", "configs/centerpoint/centerpoint_voxelnet_jrdb_gha.py")],
    "scannet": [("3DETR", "configs/3detr/3detr_scannet.py"),
                ("3DETR + GHA", "configs/3detr/3detr_scannet_gha.py")],
}


def add_arguments(parser) -> None:
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per case (median reported)")
    parser.add_argument("--cases", default="kitti,jrdb,scannet", help="comma-separated subset of " + ",".join(CASES))
    parser.add_argument("--device", default="cpu")


def kitti_points() -> (np.ndarray, str):
    path = os.path.join(SHARED, "kitti", "training", "velodyne", "000000.bin")
    if os.path.exists(path):
        return np.fromfile(path, dtype=np.float32).reshape(-1, 4), "KITTI 000000 (real)"
    g = np.random.default_rng(0)
    pts = np.concatenate([g.uniform([0, -40, -3], [70, 40, 1], (120000, 3)), g.uniform(0, 1, (120000, 1))], 1)
    return pts.astype(np.float32), "synthetic, KITTI-sized"


def jrdb_points() -> (np.ndarray, str):
    root = os.path.join(SHARED, "jrdb", "train_dataset", "pointclouds")
    upper = os.path.join(root, "upper_velodyne", "bytes-cafe-2019-02-07_0", "000000.pcd")
    lower = os.path.join(root, "lower_velodyne", "bytes-cafe-2019-02-07_0", "000000.pcd")
    if os.path.exists(upper) and os.path.exists(lower):
        from lidar3d.datasets.io.pcd_reader import pcd_points, read_pcd

        pts = np.concatenate([pcd_points(read_pcd(upper)), pcd_points(read_pcd(lower))])
        # sensor frames are not merged here (no calibration needed for timing); both clouds are kept
        return pts[:, :4].astype(np.float32), "JRDB bytes-cafe 000000, upper + lower (real)"
    g = np.random.default_rng(0)
    pts = np.concatenate([g.uniform([-25, -25, -1], [25, 25, 3], (36000, 3)), g.uniform(0, 1, (36000, 1))], 1)
    return pts.astype(np.float32), "synthetic, JRDB-sized"


def room_points() -> (np.ndarray, str):
    from lidar3d.datasets.synthetic.sim_rooms import SimRooms

    room = SimRooms(split="val", num_samples=1, num_points=40000, seed=0).get_sample(0)
    return np.asarray(room["points"], dtype=np.float32), "SimRooms room, 40k points"


def run(args) -> Dict[str, object]:
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.registry import MODELS, build

    device = torch.device(args.device)
    loaders = dict(kitti=kitti_points, jrdb=jrdb_points, scannet=room_points)
    rows: List[Dict[str, object]] = []
    for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
        if case not in CASES:
            raise KeyError(f"unknown case {case!r}; known: {sorted(CASES)}")
        pts, source = loaders[case]()
        for name, cfg_path in CASES[case]:
            cfg = Config.fromfile(os.path.join(REPO, cfg_path))
            torch.manual_seed(0)
            model = build(cfg.to_dict()["model"], MODELS).to(device).eval()
            p = pts
            pcr = getattr(model, "point_cloud_range", None)
            if pcr is not None:  # the test pipeline's PointsRangeFilter
                lo, hi = np.array(pcr[:3]), np.array(pcr[3:])
                p = pts[((pts[:, :3] >= lo) & (pts[:, :3] < hi)).all(1)]
            batch = collate([dict(points=p)])
            batch["points"] = batch["points"].to(device)

            def step():
                with torch.no_grad():
                    return model.predict(batch)
            t = median_time(step, repeat=args.repeat, warmup=1, device=device)
            rows.append(dict(model=name, config=os.path.basename(cfg_path), input=source, points=int(p.shape[0]),
                             ms_per_frame=1000 * t))
            print(rows[-1], flush=True)
    body = ("End-to-end `model.predict` on one frame (batch 1), untrained weights (timing does not depend on "
            "them except through the number of boxes reaching NMS), median of the timed runs after one warm-up.\n\n"
            + markdown_table(rows, ["model", "config", "input", "points", "ms_per_frame"]))
    if not args.no_write:
        write_section("Detection latency (CenterPoint, 3DETR)", body,
                      f"python tools/benchmark.py detection --threads {args.threads} --repeat {args.repeat} --cases {args.cases} "
                      f"--device {args.device}")
    return dict(rows=rows)
