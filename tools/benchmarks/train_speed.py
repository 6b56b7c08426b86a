"""Training speed of the full-size configs: seconds per iteration, peak memory, AMP off and on.

    python tools/benchmark.py train_speed [--configs A.py,B.py] [--iters 20] [--warmup 3] [--amp off,on]
                                          [--device cuda]

Each config is built as ``tools/train.py`` would build it (``Runner.from_cfg``, work dir in a
temporary folder), then ``Runner.train_step`` runs ``--warmup`` untimed and ``--iters`` timed
iterations on batches drawn beforehand from its training loader, so data loading is not in the
time. ``s/iter``: median over the timed iterations (device synchronised). ``saved MB``: what
autograd saves for backward in one more step (the activation memory, on any device);
``CUDA peak MB``: ``torch.cuda.max_memory_allocated`` over the timed iterations.
``amp on`` is the config's ``amp=True``: float16 autocast with a GradScaler on CUDA, bfloat16
autocast on a CPU where a bfloat16 matmul is faster than float32 (elsewhere the runner keeps float32
and the row says so).
"""
from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time

import torch

from .common import REPO, SavedTensorBytes, markdown_table, sync, write_section

CONFIGS = ["configs/minkunet/minkunet34_simrooms_5cm.py",
           "configs/minkunet/minkunet34_simrooms_5cm_gha.py",
           "configs/pointnet2/pointnet2_ssg_simrooms_seg.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_gha.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb.py",
           "configs/3detr/3detr_simrooms.py",
           "configs/3detr/3detr_simrooms_gha.py",
           "configs/3detr/3detr_m_simrooms.py"]


def add_arguments(parser):
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated config paths")
    parser.add_argument("--iters", type=int, default=20, help="timed iterations per config and AMP setting")
    parser.add_argument("--warmup", type=int, default=3, help="untimed iterations first")
    parser.add_argument("--amp", default="off,on", help="comma-separated subset of off,on")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


def time_config(path: str, amp: bool, iters: int, warmup: int, device: torch.device, overrides=()) -> dict:
    """One row: build the runner of ``path`` with ``amp`` (and ``overrides``, dotlist strings), then
    time ``iters`` training steps."""
    from lidar3d.config import Config
    from lidar3d.engine import Runner

    cfg = Config.fromfile(path if os.path.isabs(path) else os.path.join(REPO, path))
    cfg.merge_from_dotlist([f"amp={amp}", *overrides])
    with tempfile.TemporaryDirectory(prefix="train_speed_") as work:
        cfg.work_dir = work
        runner = Runner.from_cfg(cfg, device=str(device))
        runner._setup_training()
        runner.model.train()
        batch_size = runner.train_dataloader.batch_size
        batches, loader = [], iter(runner.train_dataloader)
        while len(batches) < warmup + iters:
            try:
                batches.append(next(loader))
            except StopIteration:                       # a small dataset: cycle it
                loader = iter(runner.train_dataloader)
        for batch in batches[:warmup]:
            runner.train_step(batch)
        sync(device)
        if device.type == "cuda":
            torch.cuda.reset_peak_memory_stats(device)
        times = []
        for batch in batches[warmup:]:
            t = time.perf_counter()
            runner.train_step(batch)
            sync(device)
            times.append(time.perf_counter() - t)
        peak = torch.cuda.max_memory_allocated(device) / 2 ** 20 if device.type == "cuda" else None
        with SavedTensorBytes() as saved:
            runner.train_step(batches[-1])
        params = sum(p.numel() for p in runner.raw_model.parameters())
        amp_used = ("off" if not runner.amp else str(runner.amp_dtype).replace("torch.", ""))
    return {"config": os.path.basename(path), "amp": "on" if amp else "off", "autocast": amp_used,
            "params_M": params / 1e6, "batch": batch_size,
            "s/iter": statistics.median(times), "saved MB": saved.bytes / 2 ** 20, "CUDA peak MB": peak}


def run(args):
    device = torch.device(args.device)
    settings = [a.strip() for a in args.amp.split(",") if a.strip()]
    unknown = sorted(set(settings) - {"off", "on"})
    if unknown:
        raise SystemExit(f"train_speed: --amp takes off and/or on, got {unknown}")
    start = time.perf_counter()
    rows = []
    for path in [c.strip() for c in args.configs.split(",") if c.strip()]:
        for setting in settings:
            rows.append(time_config(path, setting == "on", args.iters, args.warmup, device))
            print(rows[-1], flush=True)
    if not args.no_write:
        card = torch.cuda.get_device_name(device) if device.type == "cuda" else f"{torch.get_num_threads()} CPU threads"
        body = (f"Full-size configs on {card}: `Runner.train_step` on batches drawn beforehand (data loading "
                f"not timed), median of {args.iters} iterations after {args.warmup} untimed. `autocast`: the "
                "dtype the runner actually used with `amp=True`. `saved MB`: what autograd saves for backward "
                "in one step (the activations); `CUDA peak MB`: `torch.cuda.max_memory_allocated` over the timed "
                "iterations.\n\n" + markdown_table(rows) + f"\nRun time {time.perf_counter() - start:.0f} s.\n")
        write_section(f"Full-size configs: training speed ({device.type})", body,
                      "python tools/benchmark.py train_speed " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
