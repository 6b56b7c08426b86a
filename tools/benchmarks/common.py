"""Shared benchmark helpers: timing medians, memory of saved tensors, machine info, docs writer."""
from __future__ import annotations

import contextlib
import os
import platform
import re
import statistics
import subprocess
import time
from typing import Callable, ContextManager, Dict, List

import torch

from lidar3d.utils import SavedTensorBytes  # noqa: F401  (re-exported for the benchmarks)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BENCH_MD = os.path.join(REPO, "docs", "benchmarks.md")


def sync(device=None) -> None:
    if torch.cuda.is_available() and (device is None or torch.device(device).type == "cuda"):
        torch.cuda.synchronize()


def median_time(fn: Callable[[], object], repeat: int = 5, warmup: int = 1, device=None) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeat`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    sync(device)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        sync(device)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def side_by_side(fns: Dict[str, Callable[[], object]], repeat: int, block: int, device=None,
                 contexts: Dict[str, Callable[[], ContextManager]] = None) -> Dict[str, float]:
    """Median seconds of each ``fns[name]()`` over ``repeat`` rounds of alternating blocks.

    Every round runs each setting once as a block (the order reversed on odd rounds): one untimed
    call, then ``block`` timed calls, inside ``contexts[name]()`` where given (a setting that
    switches module state on for its block and off after).
    """
    contexts = contexts or {}
    times = {name: [] for name in fns}
    for r in range(repeat):
        for name in (list(fns) if r % 2 == 0 else list(fns)[::-1]):
            with contexts.get(name, contextlib.nullcontext)():
                fns[name]()
                times[name] += [median_time(fns[name], repeat=1, warmup=0, device=device) for _ in range(block)]
    return {name: sorted(v)[len(v) // 2] for name, v in times.items()}


def sgemm_gflops(repeat: int = 7) -> float:
    """GFLOP/s of a 1024^3 fp32 matmul at the current thread count: the machine's reference rate."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    return 2 * 1024 ** 3 / median_time(lambda: a @ b, repeat) / 1e9


def machine_info() -> Dict[str, str]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = dict(cpu=cpu, cores=str(os.cpu_count()), threads=str(torch.get_num_threads()),
                torch=torch.__version__, python=platform.python_version())
    if torch.cuda.is_available():
        info["gpu"] = torch.cuda.get_device_name(0)
    try:
        info["commit"] = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                                                 stderr=subprocess.DEVNULL, text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return info


def config_datasets(configs: str, split: str):
    """Yield ``(path, config dict, dataset)`` for each of the comma-separated ``configs`` (relative to the
    repository root unless absolute), with the config's ``split`` dataset built."""
    from lidar3d.config import Config
    from lidar3d.registry import DATASETS, build

    for config in [c.strip() for c in configs.split(",") if c.strip()]:
        cfg = Config.fromfile(config if os.path.isabs(config) else os.path.join(REPO, config)).to_dict()
        yield config, cfg, build(cfg[f"{split}_dataloader"]["dataset"], DATASETS)


def markdown_table(rows: List[Dict[str, object]], columns: List[str] = None) -> str:
    if not rows:
        return "(no rows)\n"
    columns = columns or list(rows[0].keys())
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return "" if v is None else str(v)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c)) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_text_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``: an interrupted write
    leaves the old file whole."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def write_section(title: str, body: str, command: str) -> None:
    """Replace (or append) the ``## title`` section of docs/benchmarks.md with ``body``.

    The section records the command and the machine so every number can be reproduced.
    """
    info = machine_info()
    header = (f"## {title}\n\nCommand: `{command}`  \nMachine: {info['cpu']}, {info['cores']} cores, "
              f"{info['threads']} torch threads, torch {info['torch']}"
              + (f", GPU {info['gpu']}" if "gpu" in info else "")
              + (f", commit {info['commit']}" if "commit" in info else "")
              + f", {time.strftime('%Y-%m-%d')}\n\n")
    section = header + body.rstrip() + "\n\n"
    text = ""
    if os.path.exists(BENCH_MD):
        with open(BENCH_MD) as f:
            text = f.read()
    if not text:
        text = "# Benchmarks\n\nEvery number below comes from the command printed with it. Timings are medians.\n\n"
    pattern = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda m: section, text)
    else:
        text = text.rstrip() + "\n\n" + section
    write_text_atomic(BENCH_MD, text)
