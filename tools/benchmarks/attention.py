"""Attention benchmark: training memory and forward+backward time of one attention block.

Thesis setting (ch. 7.4.1, fig. 7.5): 6 layers, c = 256, c_f = 128, 8 heads, 3x3x3 windows, on
surface-like voxel sets of N tokens, for Full, Local, BigBird and GHA.

* memory: bytes autograd saves for backward during the block's forward (counted on the ``meta`` device
  with the real topology, so every N is measurable; equal to a real run, see tests/test_attention_memory.py),
  plus the CUDA allocator's peak when run on a GPU;
* time: median wall time of forward + backward (topology building included, it is part of the block's
  forward), and on CPU also the process CPU time, which is what to compare on a shared machine.

Full attention stops where its saved bytes would pass ``--full-limit-gb`` (8 GB).
"""
from __future__ import annotations

import copy
import statistics
import time

import torch

from .common import SavedTensorBytes, write_section
from lidar3d.utils import strict_json

DEFAULT_SIZES = "1000,2000,4000,8000,16000,32000,64000,100000"
TYPES = "Full,Local,BigBird,GHA"


def add_arguments(parser):
    parser.add_argument("--sizes", default=DEFAULT_SIZES, help="comma-separated token counts N")
    parser.add_argument("--types", default=TYPES)
    parser.add_argument("--channels", type=int, default=256)
    parser.add_argument("--ffn-channels", type=int, default=128)
    parser.add_argument("--layers", type=int, default=6)
    parser.add_argument("--heads", type=int, default=8)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--time-max-n", type=int, default=None,
                        help="time only N up to this (default: all on CUDA, 16000 on CPU)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=1, help="untimed runs before timing")
    parser.add_argument("--full-limit-gb", type=float, default=8.0)
    parser.add_argument("--figure", default="docs/img/attention_memory.png")


def _block(att, args, device):
    from lidar3d.registry import ATTENTION, build
    torch.manual_seed(0)
    return build(dict(type="AttentionBlock", attention=dict(type=att), channels=args.channels,
                      ffn_channels=args.ffn_channels, num_layers=args.layers, num_heads=args.heads),
                 ATTENTION).to(device).train()


def _saved_bytes_meta(block, tokens, topology) -> int:
    from lidar3d.attention import Tokens
    meta_block = copy.deepcopy(block).to("meta")
    meta_tokens = Tokens(torch.empty(tokens.features.shape, device="meta"), tokens.pos.to("meta"),
                         tokens.batch.to("meta"))
    with SavedTensorBytes() as counter:
        meta_block(meta_tokens, topology.to("meta"))
    return counter.bytes


def _full_bytes_estimate(args, n) -> float:
    """Lower bound of Full's saved bytes: the attention matrix alone, [H, n, n] fp32, per layer."""
    return 4.0 * args.heads * n * n * args.layers


def _time_step(block, tokens, device, repeat, warmup=1):
    def step():
        out = block(tokens)
        out.features.sum().backward()
        block.zero_grad(set_to_none=True)

    for _ in range(warmup):
        step()
    walls, cpus = [], []
    for _ in range(repeat):
        if device.type == "cuda":
            torch.cuda.synchronize()
        w0, c0 = time.perf_counter(), time.process_time()
        step()
        if device.type == "cuda":
            torch.cuda.synchronize()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def _figure(rows, path, args, device):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for att in args.types.split(","):
        r = [x for x in rows if x["attention"] == att and x.get("saved_MB") is not None]
        if r:
            axes[0].plot([x["N"] for x in r], [x["saved_MB"] for x in r], "o-", label=att)
        t = [x for x in rows if x["attention"] == att and x.get("time_s") is not None]
        if t:
            key = "cpu_s" if device.type == "cpu" else "time_s"
            axes[1].plot([x["N"] for x in t], [x[key] for x in t], "o-", label=att)
    axes[0].axhline(args.full_limit_gb * 1024, color="grey", ls=":", lw=1)
    axes[0].set(xscale="log", yscale="log", xlabel="tokens N", ylabel="saved for backward (MB)",
                title=f"training memory, {args.layers} layers, c={args.channels}, {args.heads} heads")
    axes[1].set(xscale="log", yscale="log", xlabel="tokens N",
                ylabel="forward+backward " + ("CPU time (s)" if device.type == "cpu" else "time (s)"),
                title=f"forward + backward ({device.type})")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args):
    from lidar3d.attention.surface_tokens import surface_voxel_tokens

    device = torch.device(args.device)
    if getattr(args, "threads", None):
        torch.set_num_threads(args.threads)
    time_max = args.time_max_n if args.time_max_n is not None else (10 ** 9 if device.type == "cuda" else 16000)
    limit = args.full_limit_gb * 2 ** 30
    rows = []
    for n in [int(s) for s in args.sizes.split(",")]:
        tokens = surface_voxel_tokens(n, args.channels, device=device)
        for att in args.types.split(","):
            row = dict(N=n, attention=att)
            if att == "Full" and _full_bytes_estimate(args, n) > limit:
                row["note"] = f"skipped: > {args.full_limit_gb:g} GB"
                rows.append(row)
                continue
            block = _block(att, args, device)
            t0 = time.perf_counter()
            topology = block.build_topology(tokens)
            row["topology_s"] = time.perf_counter() - t0
            if hasattr(topology, "levels"):
                row["levels"] = len(topology.levels)
            saved = _saved_bytes_meta(block, tokens, topology)
            row["saved_MB"] = saved / 2 ** 20
            if att == "Full" and saved > limit:
                row["note"] = f"not timed: saves {saved / 2 ** 30:.1f} GB"
            elif n <= time_max:
                if device.type == "cuda":
                    torch.cuda.reset_peak_memory_stats()
                    base = torch.cuda.memory_allocated()
                row["time_s"], row["cpu_s"] = _time_step(block, tokens, device, args.repeat, args.warmup)
                if device.type == "cuda":
                    row["cuda_peak_MB"] = (torch.cuda.max_memory_allocated() - base) / 2 ** 20
            rows.append(row)
            print(strict_json.dumps(row), flush=True)
            del block, topology
    by = {(r["N"], r["attention"]): r for r in rows}
    for r in rows:
        local = by.get((r["N"], "Local"))
        if r["attention"] == "GHA" and local:
            if r.get("saved_MB") and local.get("saved_MB"):
                r["mem_vs_local"] = r["saved_MB"] / local["saved_MB"]
            if r.get("time_s") and local.get("time_s"):
                r["time_vs_local"] = r["time_s"] / local["time_s"]
                r["cpu_vs_local"] = r["cpu_s"] / local["cpu_s"]
    result = dict(device=str(device), channels=args.channels, ffn_channels=args.ffn_channels,
                  layers=args.layers, heads=args.heads, threads=torch.get_num_threads(), rows=rows)
    if not args.no_write:
        import os
        from .common import REPO, markdown_table
        fig_path = args.figure if os.path.isabs(args.figure) else os.path.join(REPO, args.figure)
        os.makedirs(os.path.dirname(fig_path), exist_ok=True)
        _figure(rows, fig_path, args, device)
        cols = ["N", "attention", "levels", "saved_MB", "time_s", "cpu_s", "topology_s", "cuda_peak_MB",
                "mem_vs_local", "time_vs_local", "cpu_vs_local", "note"]
        cols = [c for c in cols if any(c in r for r in rows)]
        body = (f"One attention block, {args.layers} layers, c = {args.channels}, c_f = {args.ffn_channels}, "
                f"{args.heads} heads, 3x3x3 windows, surface-like voxel sets (`lidar3d.attention.surface_tokens`), "
                f"device {device}, {torch.get_num_threads()} threads. `saved_MB`: bytes saved for backward "
                "(training memory); `time_s`: median wall time of forward+backward incl. topology; `cpu_s`: "
                "process CPU time of the same (the fair number on a shared machine); ratios are GHA / Local.\n\n"
                + markdown_table(rows, cols) + f"\n![attention memory]({os.path.relpath(fig_path, os.path.join(REPO, 'docs'))})\n")
        write_section("Attention blocks", body, "python tools/benchmark.py attention " + _argv(args))
    return result


def _argv(args) -> str:
    parts = []
    if args.sizes != DEFAULT_SIZES:
        parts.append(f"--sizes {args.sizes}")
    if args.types != TYPES:
        parts.append(f"--types {args.types}")
    if args.time_max_n is not None:
        parts.append(f"--time-max-n {args.time_max_n}")
    if getattr(args, "threads", 2) != 2:
        parts.append(f"--threads {args.threads}")
    if args.repeat != 3:
        parts.append(f"--repeat {args.repeat}")
    if args.warmup != 1:
        parts.append(f"--warmup {args.warmup}")
    return " ".join(parts)
