"""Two one-thread trainings at a time against one two-thread training: which finishes a zoo sooner.

For each config, ``tools/train.py`` runs ``--iters`` iterations with no validation, (a) alone with
``--threads-one`` (2) torch threads, and (b) twice at the same time with one thread each. The time
per iteration is the LoggerHook's mean over the last ``--window`` iterations (start-up and the first
iterations excluded); throughput = runs x 1 / time per iteration. ``speedup`` = (b) / (a): above 1,
two one-thread jobs train more iterations per second in total.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from .common import REPO, markdown_table, write_section

CONFIGS = ["configs/minkunet/minkunet14_simrooms_10cm_cpu.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py"]


def add_arguments(parser):
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--iters", type=int, default=30)
    parser.add_argument("--window", type=int, default=10, help="iterations averaged at the end of a run")
    parser.add_argument("--threads-one", type=int, default=2, help="torch threads of the single run")


def _launch(config, threads, work, args):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    cmd = [sys.executable, os.path.join(REPO, "tools", "train.py"), os.path.join(REPO, config), "--work-dir", work,
           "--cfg-options", f"train_cfg.max_iters={args.iters}", f"train_cfg.val_interval={10 * args.iters}",
           f"default_hooks.logger.interval={args.window}", f"default_hooks.checkpoint.interval={10 * args.iters}"]
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)


def _seconds_per_iter(work, iters):
    with open(os.path.join(work, "log.jsonl")) as f:
        records = [json.loads(line) for line in f if line.strip()]
    last = [r for r in records if r.get("mode") == "train" and r.get("iter") == iters and "time" in r]
    if not last:
        raise RuntimeError(f"{work}/log.jsonl has no training record at iteration {iters}")
    return float(last[-1]["time"])


def run(args):
    rows = []
    for config in args.configs.split(","):
        root = tempfile.mkdtemp(prefix="bench_threads_")
        single = os.path.join(root, "single")
        p = _launch(config, args.threads_one, single, args)
        if p.wait():
            raise RuntimeError(f"{config}: the {args.threads_one}-thread run failed (rc {p.returncode})")
        pair = [os.path.join(root, f"pair{i}") for i in range(2)]
        procs = [_launch(config, 1, w, args) for w in pair]
        if any(q.wait() for q in procs):
            raise RuntimeError(f"{config}: a one-thread run failed")
        t_one = _seconds_per_iter(single, args.iters)
        t_pair = [_seconds_per_iter(w, args.iters) for w in pair]
        rows.append(dict(config=os.path.basename(config), one_run_s_per_iter=t_one, pair_s_per_iter=max(t_pair),
                         one_run_iters_per_s=1 / t_one, pair_iters_per_s=sum(1 / t for t in t_pair),
                         speedup=sum(1 / t for t in t_pair) * t_one))
        print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"Training iterations per second on this machine: one run with {args.threads_one} torch threads "
                "against two runs at once with one thread each (no validation, the LoggerHook's mean time of "
                f"iterations {args.iters - args.window + 1}-{args.iters}). speedup = pair / one run.\n\n"
                + markdown_table(rows))
        write_section("Two one-thread trainings against one two-thread training", body,
                      "python tools/benchmark.py threads " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
