"""CPU training with glibc's default malloc settings against ``keep_freed_memory`` (lidar3d.utils.malloc).

    python tools/benchmark.py malloc [--configs A.py,B.py] [--iters 40] [--window 20] [--repeats 3]

For each config, ``tools/train.py`` runs ``--iters`` iterations with no validation and one torch thread,
``--repeats`` times each way in alternation (default settings with ``--keep-malloc-defaults``, then the
tools' own setting). s/iter: the LoggerHook's mean over the last ``--window`` iterations, median over the
repeats; sys s/iter: the run's system CPU time (from ``wait4``) over its iterations, median over the
repeats, which is where page faults show. ratio = tuned / default s/iter.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile

from .common import REPO, markdown_table, write_section
from .threads import _seconds_per_iter

CONFIGS = ["configs/minkunet/minkunet14_simrooms_10cm_cpu.py",
           "configs/pointnet2/pointnet2_ssg_simrooms_seg_cpu.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_cpu.py",
           "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py",
           "configs/3detr/3detr_simrooms_cpu.py"]


def add_arguments(parser):
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated config paths")
    parser.add_argument("--iters", type=int, default=40)
    parser.add_argument("--window", type=int, default=20, help="iterations averaged at the end of a run")
    parser.add_argument("--repeats", type=int, default=3)


def _train(config, work, tuned, args):
    """One short run; returns (s/iter of the last window, system CPU seconds per iteration)."""
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, os.path.join(REPO, "tools", "train.py"), os.path.join(REPO, config), "--work-dir", work,
           "--threads", "1", "--cfg-options",
           f"train_cfg={{'by_epoch': False, 'max_iters': {args.iters}, 'val_interval': {10 * args.iters}}}",
           f"default_hooks.logger.interval={args.window}",
           f"default_hooks.checkpoint.interval={10 * args.iters}"]
    if not tuned:
        cmd.append("--keep-malloc-defaults")
    os.makedirs(work, exist_ok=True)
    out = os.path.join(work, "train.out")
    with open(out, "w") as f:
        p = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=f, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(p.pid, 0)
    if os.waitstatus_to_exitcode(status):
        with open(out) as f:
            tail = f.read()[-2000:]
        raise RuntimeError(f"{config}: tools/train.py failed ({' '.join(cmd)}):\n{tail}")
    return _seconds_per_iter(work, args.iters), usage.ru_stime / args.iters


def run(args):
    rows = []
    for config in args.configs.split(","):
        root = tempfile.mkdtemp(prefix="bench_malloc_")
        runs = {False: [], True: []}
        for k in range(args.repeats):
            for tuned in (False, True):
                runs[tuned].append(_train(config, os.path.join(root, f"{int(tuned)}_{k}"), tuned, args))
        med = {t: (statistics.median(r[0] for r in v), statistics.median(r[1] for r in v)) for t, v in runs.items()}
        rows.append({"config": os.path.basename(config),
                     "default s/iter": round(med[False][0], 3), "tuned s/iter": round(med[True][0], 3),
                     "ratio": round(med[True][0] / med[False][0], 3),
                     "default sys s/iter": round(med[False][1], 3), "tuned sys s/iter": round(med[True][1], 3)})
        print(rows[-1], flush=True)
    if not args.no_write:
        body = ("Training seconds per iteration with one torch thread, glibc's default malloc settings "
                "(`--keep-malloc-defaults`) against the tools' `keep_freed_memory` (32 MiB mmap threshold, "
                f"1 GiB trim threshold); the LoggerHook's mean of iterations {args.iters - args.window + 1}-"
                f"{args.iters}, median of {args.repeats} runs each way in alternation. sys s/iter: system CPU "
                "time per iteration (page faults). ratio = tuned / default.\n\n" + markdown_table(rows))
        write_section("glibc malloc settings and CPU training speed", body,
                      "python tools/benchmark.py malloc " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
