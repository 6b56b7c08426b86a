"""End-to-end detection latency per frame (batch 1), and CenterPoint's time by stage: voxelisation,
VFE, sparse encoder, BEV backbone + FPN, head, decode + NMS (with the dense part's GFLOP/s against sgemm).

Cases (real scans where ../shared/data has them, otherwise a same-sized synthetic stand-in):
  * CenterPoint (KITTI config) on KITTI frame 000000 (~120k points), with and without GHA;
  * CenterPoint (JRDB fine-grid config) on the JRDB frame (upper + lower Velodyne, ~36k points);
  * 3DETR (ScanNet config) on a SimRooms room of 40k points, with and without point GHA.

    python tools/benchmark.py detection [--threads 2] [--repeat 3] [--cases kitti,jrdb,scannet] [--device cpu]
"""
from __future__ import annotations

import copy
import os
import statistics
from typing import Dict, List

import numpy as np
import torch

from .common import REPO, markdown_table, median_time, sgemm_gflops, write_section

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


STAGES = ["voxelize", "VFE", "sparse encoder", "BEV backbone + FPN", "head", "decode + NMS"]


def dense_flops(modules, run) -> int:
    """FLOPs (2 per multiply-add) of every Conv2d / ConvTranspose2d in ``modules`` during ``run()``."""
    total = [0]

    def hook(m, inputs, out):
        if isinstance(m, torch.nn.ConvTranspose2d):   # each input pixel meets the whole kernel
            pixels = inputs[0].shape[0] * inputs[0].shape[2] * inputs[0].shape[3]
        else:
            pixels = out.shape[0] * out.shape[2] * out.shape[3]
        per_pixel = m.in_channels // m.groups * m.out_channels * m.kernel_size[0] * m.kernel_size[1]
        total[0] += 2 * pixels * per_pixel

    handles = [m.register_forward_hook(hook) for mod in modules for m in mod.modules()
               if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d))]
    try:
        run()
    finally:
        for h in handles:
            h.remove()
    return total[0]


SPARSE_PARTS = ["kernel maps", "convs", "GEMMs alone"]


def sparse_encoder_parts(encoder, fresh, repeat: int, device) -> Dict[str, float]:
    """Median seconds, over ``repeat`` instrumented forwards of ``encoder(fresh())``, of its kernel-map
    builds, of its conv calls (``apply_kernel_map``) and of those convs' GEMMs replayed alone
    (``sparse_flops.gemms_alone``): the part of the encoder's time that gather-GEMM-scatter cannot remove."""
    from .sparse_flops import conv_timer, map_build_timer

    parts = {k: [] for k in SPARSE_PARTS}
    for _ in range(max(1, repeat)):
        records, builds = [], []
        with conv_timer(records, device), map_build_timer(builds, device):
            encoder(fresh())
        parts["kernel maps"].append(sum(builds))
        parts["convs"].append(sum(r[5] for r in records))
        parts["GEMMs alone"].append(sum(r[6] for r in records))
    return {k: statistics.median(v) for k, v in parts.items()}


def centerpoint_stages(model, batch, repeat: int, device) -> Dict[str, float]:
    """Median seconds of each stage of a CenterPoint ``predict`` (``STAGES``), each timed on the
    previous stage's output; VFE = the voxel encoder minus its voxelisation, decode + NMS = the head's
    ``predict`` minus its forward. Also ``dense GFLOP`` of the BEV backbone, FPN and head convs."""
    from lidar3d.sparse import SparseTensor

    vn, head = model.backbone, model.head
    pts = model._points(batch)
    out: Dict[str, float] = {}
    with torch.no_grad():
        t_vox = median_time(lambda: vn.voxel_encoder._voxelize(pts), repeat, device=device)
        t_enc = median_time(lambda: vn.voxel_encoder(pts, 1), repeat, device=device)
        voxels = vn.voxel_encoder(pts, 1)
        out["voxelize"], out["VFE"] = t_vox, max(0.0, t_enc - t_vox)
        # a fresh SparseTensor per call: kernel maps cached on ``voxels`` would be reused otherwise
        fresh = lambda: SparseTensor(voxels.features, voxels.coords, voxels.stride, batch_size=voxels.batch_size,  # noqa: E731
                                     spatial_shape=voxels.spatial_shape)
        out["sparse encoder"] = median_time(lambda: vn.middle_encoder(fresh()), repeat, device=device)
        out.update(sparse_encoder_parts(vn.middle_encoder, fresh, repeat, device))
        bev = vn.middle_encoder(voxels)

        def dense():
            feats = vn.backbone(bev)
            feats = vn.neck(feats) if vn.neck is not None else feats[-1]
            if model.neck is not None:
                feats = model.neck(feats)
            return feats
        out["BEV backbone + FPN"] = median_time(dense, repeat, device=device)
        feats = dense()
        t_head = median_time(lambda: head(feats), repeat, device=device)
        t_pred = median_time(lambda: head.predict(feats), repeat, device=device)
        out["head"], out["decode + NMS"] = t_head, max(0.0, t_pred - t_head)
        modules = [m for m in (vn.backbone, vn.neck, model.neck, head) if m is not None]
        out["dense GFLOP"] = (dense_flops(modules, lambda: head(dense()))) / 1e9
        out["dense s"] = out["BEV backbone + FPN"] + out["head"]
    return out


def run(args) -> Dict[str, object]:
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.models import fuse_conv_bn
    from lidar3d.registry import MODELS, build

    device = torch.device(args.device)
    loaders = dict(kitti=kitti_points, jrdb=jrdb_points, scannet=room_points)
    rows: List[Dict[str, object]] = []
    stage_rows: List[Dict[str, object]] = []
    sparse_rows: List[Dict[str, object]] = []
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

            models = {name: model}
            if hasattr(model.backbone, "middle_encoder"):   # CenterPoint: also with its dense conv + BN folded
                folded = copy.deepcopy(model)
                fuse_conv_bn(folded)
                models[f"{name}, conv+BN folded"] = folded
            frame = {}
            for variant, m in models.items():             # warm-up
                frame[variant] = []
                with torch.no_grad():
                    m.predict(batch)
            for r in range(args.repeat):                  # the variants alternate, round by round
                for variant, m in models.items():
                    with torch.no_grad():
                        frame[variant].append(median_time(lambda: m.predict(batch), repeat=1, warmup=0,
                                                          device=device))
            for variant, m in models.items():
                rows.append(dict(model=variant, config=os.path.basename(cfg_path), input=source,
                                 points=int(p.shape[0]), ms_per_frame=1000 * statistics.median(frame[variant])))
                if hasattr(m.backbone, "middle_encoder"):   # CenterPoint: where the time goes
                    st = centerpoint_stages(m, batch, args.repeat, device)
                    stage_rows.append(dict(model=variant, input=source.split(",")[0],
                                           **{f"{k} ms": 1000 * st[k] for k in STAGES},
                                           **{"sum ms": 1000 * sum(st[k] for k in STAGES),
                                              "dense GFLOP": st["dense GFLOP"],
                                              "dense GFLOP/s": st["dense GFLOP"] / st["dense s"]}))
                    sparse_rows.append(dict(model=variant, input=source.split(",")[0],
                                            **{"sparse encoder ms": 1000 * st["sparse encoder"]},
                                            **{f"{k} ms": 1000 * st[k] for k in SPARSE_PARTS},
                                            **{"GEMM share of encoder": st["GEMMs alone"] / st["sparse encoder"]}))
                    print(stage_rows[-1], sparse_rows[-1], flush=True)
                print(rows[-1], flush=True)
    body = ("End-to-end `model.predict` on one frame (batch 1), untrained weights (timing does not depend on "
            "them except through the number of boxes reaching NMS), median of the timed runs after one warm-up. "
            "`conv+BN folded`: a copy of the same model with `lidar3d.models.fuse_conv_bn` applied (each eval "
            "BatchNorm folded into the dense conv before it; the outputs are the same), its frames timed in "
            "rounds alternating with the unfolded model's.\n\n"
            + markdown_table(rows, ["model", "config", "input", "points", "ms_per_frame"]))
    if stage_rows and device.type == "cpu":
        gemm = sgemm_gflops()
        body += ("\nCenterPoint by stage (each stage timed alone on the previous one's output, medians; "
                 "`dense GFLOP`: the BEV backbone, FPN and head convolutions; `dense GFLOP/s` = dense GFLOP / "
                 f"(BEV backbone + FPN + head time); sgemm 1024^3 on this machine: {gemm:.0f} GFLOP/s):\n\n"
                 + markdown_table(stage_rows)
                 + "\nCenterPoint's sparse encoder by part (medians of instrumented forwards, fresh kernel maps): "
                 "`kernel maps`: the map builds; `convs`: the sparse conv calls; `GEMMs alone`: those convs' GEMMs "
                 "replayed through the same chunk layouts with no gather and no sum (`tools/benchmarks/sparse_flops.py`), "
                 "the part of the encoder's time that a gather-GEMM-scatter conv cannot remove; the rest of the "
                 "encoder is its BatchNorms, ReLUs and the BEV scatter:\n\n"
                 + markdown_table(sparse_rows))
    if not args.no_write:
        write_section("Detection latency (CenterPoint, 3DETR)", body,
                      f"python tools/benchmark.py detection --threads {args.threads} --repeat {args.repeat} --cases {args.cases} "
                      f"--device {args.device}")
    return dict(rows=rows, stages=stage_rows, sparse_parts=sparse_rows)
