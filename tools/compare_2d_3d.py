#!/usr/bin/env python
"""The 2D-vs-3D person-detection study (thesis chapter 6): DR-SPAAM vs CenterPoint (and their late
fusion) on the same frames; writes a markdown report, results.json and PNG plots.

    python tools/compare_2d_3d.py configs/study/compare_sim3d_jrdb.py \
        --laser-checkpoint work_dirs/dr_spaam/latest.pth --lidar-checkpoint work_dirs/cp/latest.pth \
        [--out-dir work_dirs/study] [--max-frames N] [--device cuda] [--cfg-options k=v ...]

The study config names the two detectors (``laser_detector`` / ``lidar_detector``: ``config=`` a model
config file or ``model=`` a model dict, and ``checkpoint=``), the evaluation ``dataset`` (its samples
need points, a 2D-laser history, person boxes), ``box_height`` (``dict(cz=, dz=)``, or
``dict(dataset=..., num_frames=N)`` to average the training boxes, thesis 6.2), ``fusion`` (LateFusion
arguments), ``max_range`` (m, detections beyond it dropped), ``precise_bn``
(``dict(dataset=..., num_frames=N)``: recompute BN statistics on training frames first) and ``study`` (radii, distance_bins, crowd_bins).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils import strict_json  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Compare a 2D-laser and a 3D-LiDAR person detector.")
    p.add_argument("config", help="study config (see configs/study)")
    p.add_argument("--laser-checkpoint")
    p.add_argument("--lidar-checkpoint")
    p.add_argument("--out-dir", default="work_dirs/study")
    p.add_argument("--img-dir", help="where the PNGs go (default: --out-dir)")
    p.add_argument("--max-frames", type=int)
    p.add_argument("--device", help="cuda or cpu (default: cuda when available)")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE")
    return p.parse_args(argv)


def _plain(v):
    return v.to_dict() if hasattr(v, "to_dict") else dict(v)


def build_detector(spec: dict, checkpoint=None, where: str = ""):
    """A model from ``spec`` (``config`` file or ``model`` dict) with ``checkpoint`` weights if given."""
    from lidar3d.config import Config
    from lidar3d.registry import MODELS, build

    if "model" in spec:
        model_cfg = _plain(spec["model"])
    elif "config" in spec:
        model_cfg = _plain(Config.fromfile(spec["config"])["model"])
    else:
        raise KeyError(f"study config {where}: give config='file.py' or model=dict(...)")
    model = build(model_cfg, MODELS)
    ckpt = checkpoint or spec.get("checkpoint")
    if ckpt:
        from lidar3d.engine.checkpoint import load_model_weights
        load_model_weights(model, ckpt, strict=True)
    return model


def main(argv=None):
    args = parse_args(argv)
    import torch
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build
    from lidar3d.study.late_fusion import LateFusion
    from lidar3d.study.lift_boxes import mean_box_height
    from lidar3d.study.study_frames import collect_frames
    from lidar3d.study.study_report import add_fusion, run_study, write_report

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    for key in ("laser_detector", "lidar_detector", "dataset"):
        if key not in cfg:
            raise KeyError(f"{args.config}: study configs need '{key}'")
    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    laser = build_detector(_plain(cfg["laser_detector"]), args.laser_checkpoint, "laser_detector")
    lidar = build_detector(_plain(cfg["lidar_detector"]), args.lidar_checkpoint, "lidar_detector")
    dataset = build(_plain(cfg["dataset"]), DATASETS)
    bh = _plain(cfg.get("box_height") or {})
    if "cz" not in bh:
        if "dataset" not in bh:
            raise KeyError(f"{args.config}: box_height needs cz/dz or dataset=... (training boxes to average)")
        src = build(dict(bh["dataset"]), DATASETS)
        n = min(int(bh.get("num_frames", 20)), len(src))
        bh = mean_box_height([src[i]["gt_boxes"] for i in range(n)])
    if cfg.get("precise_bn"):
        from lidar3d.engine.precise_bn import precise_bn
        pb = _plain(cfg["precise_bn"])
        src = build(dict(pb["dataset"]), DATASETS)
        calib = [src[i] for i in range(min(int(pb.get("num_frames", 20)), len(src)))]
        for model in (laser, lidar):
            precise_bn(model.to(device), calib, device=torch.device(device))
            model.eval()
    n = len(dataset) if args.max_frames is None else min(args.max_frames, len(dataset))
    frames = collect_frames(dataset, laser, lidar, bh, indices=range(n), device=device, max_range=cfg.get("max_range"))
    add_fusion(frames, LateFusion(**_plain(cfg.get("fusion") or {})))
    names = dict(laser="DR-SPAAM", lidar="CenterPoint", fusion="Late fusion")
    names.update(dict(cfg.get("names") or {}))
    res = run_study(frames, names, **_plain(cfg.get("study") or {}))
    res["box_height"] = bh
    res["device"] = device
    paths = write_report(res, args.out_dir, title=str(cfg.get("title", "2D vs 3D person detection")),
                         img_dir=args.img_dir)
    print(strict_json.dumps(res["table_6_1"], indent=1))
    print("wrote " + ", ".join(paths.values()))
    return res, paths


if __name__ == "__main__":
    main()
