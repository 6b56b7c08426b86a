#!/usr/bin/env python
"""Draw samples of a dataset as PNGs (headless matplotlib), to see what a (synthetic) world looks like.

    python tools/visualize.py configs/_base_/datasets/sim2d_drow.py --indices 0 5 --out vis/
    python tools/visualize.py configs/_base_/datasets/sim3d_jrdb.py --split val --out vis/
    python tools/visualize.py configs/_base_/datasets/simrooms.py --cfg-options val_dataloader.dataset.num_points=20000

The dataset is the config's ``<split>_dataloader.dataset`` (default ``val``). Per sample it writes
``<name>_<index>_laser.png`` (2D scans + person centres) when the sample has ``scans``,
``_bev.png`` (points coloured by height or RGB, with boxes) and ``_semantic.png`` when it has
``points``, and ``_camera.png`` when it carries camera calibration.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Draw dataset samples as PNG images.")
    p.add_argument("config", help="config file with <split>_dataloader.dataset")
    p.add_argument("--split", default="val", choices=["train", "val", "test"], help="which dataloader's dataset")
    p.add_argument("--indices", type=int, nargs="+", default=[0], help="sample indices to draw")
    p.add_argument("--out", default="vis", help="output folder")
    p.add_argument("--extent", type=float, default=None, help="half width of the BEV window in metres")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE", help="override config keys")
    return p.parse_args(argv)


def draw_sample(sample, prefix, class_names=None, extent=None):
    """Write every view that applies to ``sample``; returns the written paths."""
    from lidar3d.visualization.bev_laser2d import plot_laser2d_sample
    from lidar3d.visualization.bev_points import plot_points_bev
    from lidar3d.visualization.camera_view import plot_camera_view

    written = []
    if "scans" in sample:
        written.append(prefix + "_laser.png")
        plot_laser2d_sample(sample, written[-1], extent=extent or 12.0)
    if "points" in sample:
        written.append(prefix + "_bev.png")
        plot_points_bev(sample, written[-1], class_names=class_names, extent=extent,
                        point_size=1.5 if sample["points"].shape[1] >= 6 else 0.8)
        if "pts_semantic_mask" in sample:
            written.append(prefix + "_semantic.png")
            plot_points_bev(sample, written[-1], color_by="semantic", extent=extent,
                            point_size=1.5 if sample["points"].shape[1] >= 6 else 0.8)
    if "calib" in sample.get("meta", {}) and "gt_bboxes_2d" in sample:
        written.append(prefix + "_camera.png")
        plot_camera_view(sample, written[-1])
    return written


def main(argv=None):
    args = parse_args(argv)
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    key = f"{args.split}_dataloader"
    if key not in cfg or "dataset" not in cfg[key]:
        raise SystemExit(f"{args.config}: no {key}.dataset to draw")
    ds_cfg = cfg[key]["dataset"]
    dataset = build(ds_cfg.to_dict() if hasattr(ds_cfg, "to_dict") else dict(ds_cfg), DATASETS)
    os.makedirs(args.out, exist_ok=True)
    name = os.path.splitext(os.path.basename(args.config))[0]
    classes = getattr(dataset, "DET_CLASSES", None) or dataset.metainfo.get("classes")
    for i in args.indices:
        if not 0 <= i < len(dataset):
            raise SystemExit(f"index {i} out of range: the dataset has {len(dataset)} samples")
        for path in draw_sample(dataset[i], os.path.join(args.out, f"{name}_{i}"), classes, args.extent):
            print(path)


if __name__ == "__main__":
    main()
