"""Attention weight against token distance, GHA and Local, untrained and trained (thesis fig. 7.7).

    python tools/benchmark.py attention_distance [--gha-checkpoint CKPT] [--local-checkpoint CKPT]
                                                 [--queries 64] [--scene 0]

The block of ``configs/minkunet/minkunet14_simrooms_10cm_cpu_{gha,local}.py`` runs on one SimRooms val
room; for sampled query tokens of its first layer the effective weight ``w_ij`` of every token ``j``
is read off by autograd: the attention output is ``z_i = sum_j w_ij v_j`` and does not depend on ``v``
otherwise, so ``d z_i / d v_j`` summed over a head's channels is ``d_head * w_ij`` (through GHA's
coarsening a coarse token's weight reaches each fine token it averages). The table gives the share
of a query's attention within each distance band and the mean weight of one token at that distance;
the figure plots the latter, averaged over queries and heads.
"""
from __future__ import annotations

import os
from typing import Dict, List, Optional

import numpy as np

from benchmarks.common import REPO, markdown_table, write_section

CONFIGS = {"GHA": "configs/minkunet/minkunet14_simrooms_10cm_cpu_gha.py",
           "Local": "configs/minkunet/minkunet14_simrooms_10cm_cpu_local.py"}
BANDS = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, np.inf)


def add_arguments(p) -> None:
    p.add_argument("--gha-checkpoint", default="work_dirs/zoo/minkunet14_simrooms_10cm_cpu_gha_s0/iter_1500.pth")
    p.add_argument("--local-checkpoint", default="work_dirs/zoo/minkunet14_simrooms_10cm_cpu_local_s0/iter_1500.pth")
    p.add_argument("--queries", type=int, default=64, help="query tokens sampled from the room")
    p.add_argument("--scene", type=int, default=0, help="SimRooms val room")


def effective_weights(kind: str, checkpoint: Optional[str], scene: int, queries: int, seed: int = 0):
    """``(distances [Q, N] metres, weights [Q, H, N])`` of the first attention layer."""
    import torch
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.engine.checkpoint import load_model_weights
    from lidar3d.registry import DATASETS, MODELS, build

    torch.manual_seed(seed)
    cfg = Config.fromfile(os.path.join(REPO, CONFIGS[kind]))
    model = build(cfg.model.to_dict(), MODELS).eval()
    if checkpoint:
        load_model_weights(model, os.path.join(REPO, checkpoint) if not os.path.isabs(checkpoint) else checkpoint)
    ds = build(dict(cfg.val_dataloader.dataset.to_dict(), num_samples=max(scene + 1, 1)), DATASETS)
    batch = collate([ds[scene]])
    block = model.backbone.attention
    seen: Dict[str, object] = {}

    def grab_tokens(module, args):
        seen.setdefault("pos", args[0].pos.detach())

    def grab_call(module, args, kwargs, out):
        if kwargs.get("layer", 0) == 0 and "args" not in seen:
            seen["args"], seen["kwargs"] = args, kwargs

    h1 = block.register_forward_pre_hook(grab_tokens)
    h2 = block.attention.register_forward_hook(grab_call, with_kwargs=True)
    with torch.no_grad():
        model.predict(batch)
    h1.remove()
    h2.remove()
    q, k, v, topology, pos_embed, codes = seen["args"][:6]
    pos = seen["pos"]
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(pos), size=min(queries, len(pos)), replace=False)
    weights = []
    for i in picks:
        vv = torch.zeros_like(v, requires_grad=True)
        z = block.attention(q.detach(), k.detach(), vv, topology, pos_embed, codes, 0.0, layer=0)
        z[int(i)].sum().backward()
        weights.append((vv.grad.sum(-1) / v.shape[-1]).T.numpy())        # [H, N]
    dist = torch.cdist(pos[picks], pos).numpy()
    return dist, np.stack(weights)


def summarize(dist: np.ndarray, w: np.ndarray) -> Dict[str, float]:
    """Share of the attention mass in each band, and the mean weight of one token in it."""
    out = {}
    mass = w.sum(-1, keepdims=True)                                      # [Q, H, 1]: 1 (softmax)
    for lo, hi in zip(BANDS[:-1], BANDS[1:]):
        inside = (dist >= lo) & (dist < hi)                               # [Q, N]
        band = f"{lo:g}-{hi:g} m" if np.isfinite(hi) else f">= {lo:g} m"
        share = (w * inside[:, None, :]).sum(-1) / mass[..., 0]
        count = np.maximum(inside.sum(-1), 1)
        out[f"share {band}"] = float(share.mean())
        out[f"per token {band}"] = float(((w * inside[:, None, :]).sum(-1) / count[:, None]).mean())
    return out


def plot(curves: Dict[str, tuple], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges = np.linspace(0, 6, 31)
    centres = (edges[:-1] + edges[1:]) / 2
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (label, (dist, w)) in enumerate(curves.items()):
        mean_w = w.mean(1)                                                # [Q, N] over heads
        ys = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = (dist >= lo) & (dist < hi)
            v = mean_w[m].mean() if m.any() else 0.0
            ys.append(v if v > 0 else np.nan)                             # Local: zero outside its window
        ax.plot(centres, ys, color=f"C{i // 2}", linestyle="-" if "trained" in label and "un" not in label else "--",
                marker="o", ms=2, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("distance between query and token (m)")
    ax.set_ylabel("mean attention weight of one token")
    ax.legend(fontsize=8)
    ax.set_title("first attention layer, one SimRooms val room", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args) -> dict:
    curves, rows = {}, []
    for kind, ckpt in (("GHA", args.gha_checkpoint), ("Local", args.local_checkpoint)):
        for state in ("untrained", "trained"):
            path = ckpt if state == "trained" else None
            if path and not os.path.exists(os.path.join(REPO, path)):
                rows.append(dict(attention=kind, weights=state, note=f"no checkpoint {path}"))
                continue
            dist, w = effective_weights(kind, path, args.scene, args.queries)
            curves[f"{kind}, {state}"] = (dist, w)
            rows.append(dict(attention=kind, weights=state, **summarize(dist, w),
                             note=os.path.relpath(path, REPO) if path and os.path.isabs(path) else (path or "")))
    img = os.path.join(REPO, "docs", "img", "attention_vs_distance.png")
    plot(curves, img)
    cols = ["attention", "weights"] + [c for c in rows[0] if c.startswith("share")] + ["note"]
    body = (f"MinkUNet14 at 10 cm (the CPU zoo configs), attention block after the decoder's 2x-stride stage "
            f"(20 cm tokens), first layer, {args.queries} query tokens of SimRooms val room {args.scene}, all heads. "
            "`share a-b m`: the fraction of a query's attention on tokens at that distance (Local can only "
            "reach its 3x3x3 window, at most 0.35 m). Trained: the zoo runs' final checkpoints (seed 0).\n\n"
            + markdown_table(rows, cols)
            + "\nMean weight of one token against distance (log scale):\n\n![attention vs distance](img/attention_vs_distance.png)\n")
    if not args.no_write:
        write_section("Attention weight against token distance (thesis fig. 7.7)", body,
                      "python tools/benchmark.py attention_distance --threads 1")
    return {f"{r['attention']} {r['weights']}": {k: v for k, v in r.items() if k.startswith("share")} for r in rows}
