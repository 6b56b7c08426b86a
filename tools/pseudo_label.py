#!/usr/bin/env python
"""Pseudo-label the 2D-laser scans of a dataset from its camera's person boxes (thesis 5.3).

    python tools/pseudo_label.py CONFIG [--split train] [--source detections|annotations] \
        [--out-dir work_dirs/pseudo_labels] [--max-frames N] [--plot distances.png] [--cfg-options k=v ...]

CONFIG's ``<split>_dataloader.dataset`` is the dataset to label (a ``PseudoLabelDataset`` there is
unwrapped to its inner dataset): the paired synthetic world (Sim3DLidar) or JRDB (its stitched-image
detections, ``detections/detections_2d_stitched``). Writes ``<out-dir>/<name>.json`` in JRDB's
labels_3d layout plus the per-beam training view, and prints TPR / TNR of the per-beam targets
against the annotations when the dataset has them (thesis table 5.2); ``--plot`` draws the distance
distribution of the pseudo-labels against the annotations in the camera's view (thesis fig. 5.3).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils import strict_json  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Pseudo-label 2D-laser scans from camera person boxes.")
    p.add_argument("config")
    p.add_argument("--split", default="train", choices=["train", "val", "test"])
    p.add_argument("--source", default="detections", choices=["detections", "annotations"])
    p.add_argument("--out-dir", default="work_dirs/pseudo_labels")
    p.add_argument("--name", help="output file name (default: <config name>_<split>_<source>)")
    p.add_argument("--max-frames", type=int, help="label only the first N frames")
    p.add_argument("--plot", metavar="PNG", help="write the pseudo-label vs annotation distance histogram")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build
    from lidar3d.selfsup.label_writer import label_dataset, summary_stats, write_labels
    from lidar3d.selfsup.pseudo_labels import PseudoLabelConfig

    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    loader = cfg.get(f"{args.split}_dataloader") or {}
    if "dataset" not in loader:
        raise KeyError(f"{args.config}: no {args.split}_dataloader.dataset to label")
    ds_cfg = dict(loader["dataset"])
    pl_cfg = {}
    if ds_cfg.get("type") == "PseudoLabelDataset":
        pl_cfg = dict(ds_cfg.get("pseudo_label") or {})
        ds_cfg = dict(ds_cfg["dataset"])
    ds_cfg.pop("pipeline", None)
    dataset = build(ds_cfg, DATASETS)
    n = len(dataset) if args.max_frames is None else min(args.max_frames, len(dataset))
    result = label_dataset(dataset, args.source, PseudoLabelConfig(**pl_cfg), indices=range(n))
    name = args.name or f"{os.path.splitext(os.path.basename(args.config))[0]}_{args.split}_{args.source}"
    path = write_labels(result, args.out_dir, name)
    stats = summary_stats(result["stats"])
    print(strict_json.dumps(stats, indent=1))
    print(f"wrote {path}")
    if args.plot:
        from lidar3d.visualization.label_distances import plot_label_distances
        os.makedirs(os.path.dirname(os.path.abspath(args.plot)), exist_ok=True)
        plot_label_distances(result["stats"]["label_distances"], result["stats"].get("annotation_distances", []),
                             args.plot, title=f"Label distances ({args.source} boxes, {n} frames)")
        print(f"wrote {args.plot}")
    return stats


if __name__ == "__main__":
    main()
