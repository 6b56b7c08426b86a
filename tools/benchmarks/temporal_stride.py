"""Robustness to the sampling rate (thesis table 4.5): DROW T = 5 and DR-SPAAM on sub-sampled sequences.

    python tools/benchmark.py temporal_stride [--rows t5,quarter,rt] [--seeds 0,1,2] [--strides 1,2,3,4,5]

As in the thesis, the networks are trained once at the sensor's rate (the Sim2DLaser rows of
``tools/benchmark.py zoo``, whose final checkpoints this reads) and evaluated on the test split with
only every n-th scan kept (``scan_stride = n``: the T scans of a sample lie n frames apart). Values:
DistanceAP in %, mean ± sample std over the seeds.
"""
from __future__ import annotations

import os
import statistics
from typing import Dict, List

from benchmarks.common import REPO, write_section
from benchmarks.zoo import FAMILIES, run_dir

METRICS = ("AP_0.3", "AP_0.5", "peak_F1_0.5", "EER_0.5")


def add_arguments(p) -> None:
    p.add_argument("--rows", default="t5,quarter,rt", help="Sim2DLaser zoo rows to evaluate")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--strides", default="1,2,3,4,5")
    p.add_argument("--work-root", default="work_dirs/zoo")


def evaluate(row, seed: int, stride: int, root: str) -> Dict[str, float]:
    import torch
    from lidar3d.config import Config
    from lidar3d.engine import Runner
    from lidar3d.engine.checkpoint import load_model_weights

    work = run_dir(root, row, seed)
    cfg = Config.fromfile(os.path.join(REPO, row.config))
    cfg.merge_from_dotlist([f"seed={seed}", *row.overrides, f"test_dataloader.dataset.scan_stride={stride}"])
    cfg.work_dir = os.path.join(work, "stride_eval")
    runner = Runner.from_cfg(cfg, device="cpu")
    n = int(cfg.train_cfg.max_iters)
    load_model_weights(runner.raw_model, os.path.join(work, f"iter_{n}.pth"), strict=True)
    torch.manual_seed(0)
    return runner.test()


def run(args) -> dict:
    root = os.path.join(REPO, args.work_root) if not os.path.isabs(args.work_root) else args.work_root
    family = FAMILIES["sim2d"]
    rows = [r for r in family.rows if r.name in args.rows.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    strides = [int(s) for s in args.strides.split(",")]
    results: Dict[str, Dict[int, List[Dict[str, float]]]] = {}
    for row in rows:
        for stride in strides:
            for seed in seeds:
                work = run_dir(root, row, seed)
                if not os.path.exists(os.path.join(work, "log.jsonl")):
                    continue
                results.setdefault(row.name, {}).setdefault(stride, []).append(evaluate(row, seed, stride, root))
    head = ["model", "stride", "seeds"] + list(METRICS)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out = {}
    for row in rows:
        for stride, runs in sorted(results.get(row.name, {}).items()):
            cells = []
            for m in METRICS:
                v = [100 * r[m] for r in runs]
                cells.append(f"{statistics.mean(v):.1f}" + (f" ± {statistics.stdev(v):.1f}" if len(v) > 1 else ""))
            lines.append(f"| {row.label} | {stride} | {len(runs)} | " + " | ".join(cells) + " |")
            out[f"{row.name}/stride{stride}"] = {m: statistics.mean(r[m] for r in runs) for m in METRICS}
    body = ("Sim2DLaser, DROW preset (12.5 Hz), test split (200 samples); each network trained at stride 1 "
            "(the zoo's Sim2DLaser rows, final checkpoints) and evaluated with only every n-th scan kept, as "
            "in thesis table 4.5. DistanceAP (reference definition) in %, mean ± sample std over seeds "
            f"{', '.join(map(str, seeds))}.\n\n" + "\n".join(lines) + "\n")
    if not args.no_write:
        write_section("2D laser: sampling rate (thesis table 4.5)", body,
                      "python tools/benchmark.py temporal_stride " + f"--rows {args.rows} --seeds {args.seeds}")
    return out
