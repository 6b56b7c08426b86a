"""3DETR-m's distance masks: how many encoder tokens each token may attend to, per layer and config.

    python tools/benchmark.py detr_mask_reach [--configs A.py,B.py] [--split val] [--rooms 10]

3DETR-m masks each encoder layer's Full attention to a fixed radius in metres (0.16 / 0.64 / 1.44 m)
that was chosen for 2048 set-abstraction points per ScanNet room. A config with fewer encoder tokens
per room spaces them wider, so the same radii reach fewer tokens. The model runs its encoder on the
rooms (the token positions come from farthest-point sampling of the points, which no weight changes,
so an untrained model gives the positions a trained one sees); for every masked layer the table
gives the tokens per room, the radius, the median and mean number of other tokens within it, and the
fraction of tokens that reach no other token (attention to itself only). The median distance from a
token to its nearest other token says how wide the tokens are spaced.
"""
from __future__ import annotations

import os
import sys
from typing import Dict, List

from .common import config_datasets, markdown_table, write_section

CONFIGS = ["configs/3detr/3detr_m_simrooms_cpu.py", "configs/3detr/3detr_m_simrooms_cpu_scaled_masks.py",
           "configs/3detr/3detr_m_simrooms.py"]


def add_arguments(parser):
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated 3DETR-m config paths")
    parser.add_argument("--split", default="val", choices=["train", "val", "test"])
    parser.add_argument("--rooms", type=int, default=10, help="first N rooms of the split")


def layer_reach(pos, groups, radius: float) -> Dict[str, list]:
    """Per token of one masked layer: other tokens of its room within ``radius`` (m), nearest other (m)."""
    import torch

    reach, nearest = [], []
    for rows in groups:
        d = torch.cdist(pos[rows], pos[rows])
        d.fill_diagonal_(float("inf"))
        reach.append((d <= radius).sum(1))
        nearest.append(d.min(1).values)
    return dict(reach=torch.cat(reach).tolist(), nearest=torch.cat(nearest).tolist(),
                tokens=[int(r.numel()) for r in groups])


def mask_reach(model, samples) -> List[dict]:
    """Run ``model.encode`` on each sample; one record per encoder layer (in call order) of the masked layers."""
    import torch
    from lidar3d.attention.full_attention import FullAttention
    from lidar3d.datasets.collate import collate

    calls: List[dict] = []

    def hook(module, args, kwargs, _out):
        layer = int(kwargs.get("layer", 0))
        radius = module.radius(layer)
        topology = args[3]
        if radius is not None:
            calls.append(dict(radius=float(radius), **layer_reach(topology.positions[0], topology.groups, radius)))
        else:
            calls.append(None)

    handles = [m.register_forward_hook(hook, with_kwargs=True) for m in model.modules() if isinstance(m, FullAttention)]
    if not handles:
        raise SystemExit("detr_mask_reach: the model has no Full attention to mask")
    per_layer: Dict[int, dict] = {}
    model.eval()
    try:
        with torch.no_grad():
            for s in samples:
                calls.clear()
                model.encode(collate([s]))
                for i, c in enumerate(calls):
                    if c is None:
                        continue
                    acc = per_layer.setdefault(i, dict(radius=c["radius"], reach=[], nearest=[], tokens=[]))
                    for k in ("reach", "nearest", "tokens"):
                        acc[k] += c[k]
    finally:
        for h in handles:
            h.remove()
    return [dict(layer=i + 1, **acc) for i, acc in sorted(per_layer.items())]


def summary_rows(config: str, layers: List[dict]) -> List[dict]:
    import numpy as np

    rows = []
    for rec in layers:
        reach = np.asarray(rec["reach"])
        rows.append({"config": os.path.basename(config), "encoder layer": rec["layer"],
                     "tokens per room": int(np.median(rec["tokens"])), "radius m": rec["radius"],
                     "median nearest token m": float(np.median(rec["nearest"])),
                     "median tokens in reach": float(np.median(reach)), "mean tokens in reach": float(reach.mean()),
                     "share reaching none": float((reach == 0).mean())})
    return rows


def run(args):
    from lidar3d.registry import MODELS, build

    rows = []
    for config, cfg, dataset in config_datasets(args.configs, args.split):
        model = build(cfg["model"], MODELS)
        samples = [dataset[i] for i in range(min(args.rooms, len(dataset)))]
        rows += summary_rows(config, mask_reach(model, samples))
        print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"The first {args.rooms} {args.split} rooms through each config's encoder: for each distance-masked "
                "layer, the encoder tokens per room, the mask radius, the median distance from a token to its "
                "nearest other token, the median and mean number of other tokens within the radius, and the "
                "share of tokens with none (they attend to themselves only).\n\n" + markdown_table(rows))
        write_section("3DETR-m: tokens within the distance masks (tools/benchmarks/detr_mask_reach.py)", body,
                      "python tools/benchmark.py detr_mask_reach " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
