"""Model-zoo results: train every row of a family for each seed, evaluate val and test, tabulate.

    python tools/benchmark.py zoo [--families minkunet,sim2d] [--rows none,gha] [--seeds 0,1] [--jobs 2]
                                  [--train-threads N] [--work-root work_dirs/zoo] [--collect] [--no-write]

A run is one (family, row, seed): ``tools/train.py CONFIG --work-dir WORK_ROOT/<row id>_s<seed>
--cfg-options seed=<seed> <row overrides> --resume`` in its own process with one torch thread (on a
2-core machine two such jobs finish sooner than one with two threads; ``--jobs`` sets how many run at
once, ``--train-threads`` the threads of each, by default the family's ``train_threads``, and a family's
``train_env`` is added to the child's environment), then the final checkpoint is evaluated on the val and test splits. A run whose final checkpoint
exists is not retrained, and ``--resume`` continues one that was interrupted. ``--collect`` only
evaluates and tabulates what is there (a run's evaluation is kept in its ``zoo_eval.json`` and reused
while it is newer than the checkpoint).

Every evaluated run rewrites its records in ``docs/results/zoo.json`` (one record per run, split and
metric: config, overrides, seed, split, metric, value, iterations, wall seconds, parameters, commit, and
``train_threads``, the torch threads of each start, for runs trained since they were recorded),
and its learning curve (training loss and validation metric against iteration, from ``log.jsonl``) in
``docs/results/zoo_curves.json``, so the plots outlive the work directories; then each family's table is
written where it belongs (``docs/model_zoo.md`` "Results", or ``docs/benchmarks.md``) and its curves are
drawn to ``docs/img/zoo_<family>.png`` (rows with a ``figure`` to ``zoo_<family>_<figure>.png``; a plot
is kept as it is while one of its runs with records has no stored curve, so it never silently loses
rows). Wall seconds are the training iterations' own time from
``log.jsonl`` (``train_seconds``: validation excluded, robust to pauses), so they do not depend on who
launched the run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from benchmarks.common import REPO, machine_info, write_text_atomic

from lidar3d.utils import strict_json

RESULTS = os.path.join(REPO, "docs", "results", "zoo.json")
CURVES = os.path.join(REPO, "docs", "results", "zoo_curves.json")
IMG = os.path.join(REPO, "docs", "img")


@dataclass
class Row:
    name: str                       # short id inside the family, e.g. 'gha'
    config: str                     # path from the repository root
    overrides: Tuple[str, ...] = ()
    label: str = ""                 # what the table calls it
    figure: str = ""                # rows sharing one are drawn together in docs/img/zoo_<family>[_<figure>].png

    @property
    def id(self) -> str:
        return os.path.splitext(os.path.basename(self.config))[0] + (f"_{self.name}" if self.overrides else "")


@dataclass
class Family:
    title: str
    rows: List[Row]
    metrics: Tuple[str, ...]         # the columns, the first one is the headline (and the curve)
    seeds: Tuple[int, ...] = (0, 1)
    doc: str = "model_zoo"           # 'model_zoo' (docs/model_zoo.md) or 'benchmarks' (docs/benchmarks.md)
    scale: float = 1.0               # values are shown times this (100 for percent)
    per_class_prefix: str = ""       # e.g. 'IoU/': a per-class table of these keys (val, mean over seeds)
    notes: str = ""                  # what was reduced against the full configs, how to read the table
    test_overrides: Tuple[str, ...] = field(default_factory=tuple)
    train_env: Dict[str, str] = field(default_factory=dict)   # added to the training child's environment
    train_threads: int = 1           # torch threads of each training run; above 1 a run trains alone (--jobs 1)


# glibc malloc keeps freed memory instead of returning it to the kernel and faulting it in again: a
# 3DETR CPU step spent a third of its time in system time, and these cut a one-thread step beside
# another training from 2.6 to 1.8 s (configs/3detr/README.md, "Results"). glibc reads them at process
# start, so they go in the child's environment.
_KEEP_FREED_MEMORY = {"MALLOC_MMAP_THRESHOLD_": "33554432", "MALLOC_TRIM_THRESHOLD_": "4294967296",
                      "MALLOC_TOP_PAD_": "268435456"}
_MK = "configs/minkunet/minkunet14_simrooms_10cm_cpu"
_CH = "model.channels=((16,16,32),(32,32,64),(64,64,128),(64,32))"
FAMILIES: Dict[str, Family] = {
    "minkunet": Family(
        title="MinkUNet segmentation on SimRooms (attention variants)",
        rows=[Row("none", f"{_MK}.py", label="MinkUNet14, no attention"),
              Row("local", f"{_MK}_local.py", label="+ Local"),
              Row("gha", f"{_MK}_gha.py", label="+ GHA"),
              Row("bigbird", f"{_MK}_bigbird.py", label="+ BigBird"),
              Row("5cm", "configs/minkunet/minkunet14_simrooms_5cm_cpu.py", label="MinkUNet14 at 5 cm, no attention",
                  figure="5cm_3000it"),
              Row("none_2x", f"{_MK}.py", ("train_cfg.max_iters=3000",), "MinkUNet14, no attention, 3000 iterations",
                  figure="5cm_3000it"),
              Row("gha_2x", f"{_MK}_gha.py", ("train_cfg.max_iters=3000",), "+ GHA, 3000 iterations",
                  figure="5cm_3000it")],
        metrics=("mIoU", "acc"), scale=100.0, per_class_prefix="IoU/",
        notes="MinkUNet14 with about a quarter of the default widths (planes 16-32-64-128 | 128-64-48-48, "
              "16-channel stem), 10 cm voxels (the 5 cm row: the thesis resolution), batch 4, 1500 "
              "iterations of OneCycle (lr 1e-2) instead of 600 epochs (the `3000 iterations` rows: the same "
              "schedule stretched to twice the iterations, to tell whether the comparison is schedule-bound); "
              "the attention block (L = 2, c = 64, "
              "c_f = 128, 4 heads instead of L = 6, c = 256) sits after the decoder's 2x-stride stage as in "
              "thesis 7.4.1. SimRooms val: 50 rooms, test: 100 rooms, 40k points each."),
    "pointnet2": Family(
        title="PointNet++ SSG segmentation on SimRooms",
        rows=[Row("ssg", "configs/pointnet2/pointnet2_ssg_simrooms_seg_cpu.py", label="PointNet++ SSG, half width"),
              Row("ssg4k", "configs/pointnet2/pointnet2_ssg_simrooms_seg_4096pts_cpu.py",
                  label="PointNet++ SSG, half width, 4096 points"),
              Row("ssg_2x", "configs/pointnet2/pointnet2_ssg_simrooms_seg_cpu.py", ("train_cfg.max_iters=3000",),
                  "PointNet++ SSG, half width, 3000 iterations"),
              Row("ssg_4x", "configs/pointnet2/pointnet2_ssg_simrooms_seg_cpu.py", ("train_cfg.max_iters=6000",),
                  "PointNet++ SSG, half width, 6000 iterations")],
        metrics=("mIoU", "acc"), scale=100.0, per_class_prefix="IoU/",
        notes="PointNet++ SSG with half the widths of pointnet2_ssg_simrooms_seg.py in every level, batch 4 of "
              "8192-point rooms, 1500 iterations of cosine AdamW (lr 2e-3) instead of 200 epochs; val / test "
              "rooms sampled to 8192 points as in training (not the 40k points of the MinkUNet rows). The "
              "4096-point row halves the points and the set-abstraction centres (512/128/32/8) and trains "
              "3000 iterations at lr 4e-3, evaluated on 4096-point rooms. The `3000 / 6000 iterations` rows stretch the "
              "8192-point schedule to twice and four times the iterations."),
    "centerpoint_nus": Family(
        title="CenterPoint on Sim3DLidar nuScenes-like (car / pedestrian / cyclist)",
        rows=[Row("none", "configs/centerpoint/centerpoint_voxelnet_sim3d_cpu.py", label="CenterPoint"),
              Row("gha", "configs/centerpoint/centerpoint_voxelnet_sim3d_cpu_gha.py", label="CenterPoint + GHA"),
              Row("stride4", "configs/centerpoint/centerpoint_voxelnet_sim3d_cpu_stride4.py",
                  label="CenterPoint, BEV stride 4", figure="stride4")],
        metrics=("AP_car@0.7", "AP_car@0.5", "AP_pedestrian@0.5", "AP_cyclist@0.5", "mAP_bev@0.5"), scale=100.0,
        notes="BEV AP (BoxAP, VOC rule) on Sim3DLidar nuScenes-like val (100 frames) / test (200 frames) within "
              "25.6 m. Against centerpoint_voxelnet_sim3d.py: +-25.6 m x [-3, 1] m (0.1 x 0.1 x 0.2 m voxels, BEV "
              "stride 8), sparse encoder 16-32-64-64, SECOND 64 / 128 with one block per stage, FPN 64 + 64, "
              "32-channel head convs, 300 cached training frames, batch 4, 1200 iterations of OneCycle AdamW; "
              "the GHA block (L = 2, c = 64) sits at the end of the sparse encoder (thesis 7.4.2). The stride-4 row "
              "drops the encoder's last stride-2 stage (0.4 m BEV cells)."),
    "centerpoint_jrdb": Family(
        title="CenterPoint on Sim3DLidar JRDB-like (persons)",
        rows=[Row("none", "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py", label="CenterPoint"),
              Row("gha", "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu_gha.py", label="CenterPoint + GHA")],
        metrics=("jrdb/AP_centroid_default", "jrdb/AP_bev_default", "jrdb/AP_box_default"), scale=100.0,
        notes="JRDB metric (persons with >= 10 points; AP_centroid: centre closer than 0.5 m, AP_BEV / AP_box: IoU "
              "> 0.3) on Sim3DLidar JRDB-like val (100 frames) / test (200 frames) within 12.8 m. Against "
              "centerpoint_voxelnet_sim3d_jrdb.py: +-12.8 m x [-2, 2] m at 0.08 x 0.08 x 0.2 m voxels (BEV "
              "stride 4), sparse encoder 16-32-64, SECOND 64 / 128 with one block per stage, FPN 64 + 64, "
              "32-channel head convs, 300 cached training frames, batch 4, 1200 iterations of OneCycle AdamW; "
              "the GHA block (L = 2, c = 64) sits at the end of the sparse encoder (thesis 7.4.2)."),
    "3detr": Family(
        title="3DETR on SimRooms (detection)",
        rows=[Row("full", "configs/3detr/3detr_simrooms_cpu.py", label="3DETR, Full attention"),
              Row("gha", "configs/3detr/3detr_simrooms_cpu_gha.py", label="3DETR + point GHA"),
              Row("m", "configs/3detr/3detr_m_simrooms_cpu.py", label="3DETR-m"),
              Row("m_scaled", "configs/3detr/3detr_m_simrooms_cpu_scaled_masks.py",
                  label="3DETR-m, masks scaled to the token spacing")],
        metrics=("mAP_axis_aligned@0.25", "mAP_axis_aligned@0.5"), scale=100.0,
        notes="ScanNetDetMetric (VoteNet / 3DETR eval_det: per-class VOC AP of axis-aligned boxes, 18 classes) "
              "on SimRooms val (50 rooms) / test (100 rooms) of 10k points. Against 3detr_simrooms.py: 10k "
              "instead of 40k points per room, set abstraction to 512 points (64-128-128 channels), a 3-layer "
              "encoder and a 4-layer decoder of 128 channels with 64 queries, batch 4, 6000 iterations of "
              "warm-up + cosine AdamW (lr 5e-4) instead of 200 epochs. 3DETR-m masks the encoder's Full "
              "attention to 0.16 / 0.64 / 1.44 m and pools 512 -> 256 points after its first layer; at this size "
              "those radii reach 4-5x fewer tokens than at 2048 / 1024 tokens, so the scaled row, a one-seed check "
              "of the radii rather than a thesis variant, doubles them to 0.32 / 1.28 / 2.88 m (docs/benchmarks.md, "
              "\"3DETR-m: tokens within the distance masks\").",
        train_env=_KEEP_FREED_MEMORY, train_threads=2),
    "sim2d": Family(
        title="2D laser: accuracy on Sim2DLaser",
        rows=[Row("t1", "configs/lidar2d/drow_t1_sim2d.py", (_CH,), "DROW, T = 1"),
              Row("t5", "configs/lidar2d/drow_t5_sim2d.py", (_CH,), "DROW, T = 5"),
              Row("dram", "configs/lidar2d/dr_spaam_rt_sim2d.py", (_CH, "model.spatial_attention=False"),
                  "DR-AM (no spatial attention)"),
              Row("drspa", "configs/lidar2d/dr_spaam_rt_sim2d.py", (_CH, "model.auto_regressive=False"),
                  "DR-SPA (no auto-regression)"),
              Row("quarter", "configs/lidar2d/dr_spaam_rt_sim2d.py", (_CH,), "DR-SPAAM, quarter width"),
              Row("rt", "configs/lidar2d/dr_spaam_rt_sim2d.py", (), "DR-SPAAM, half width (dr_spaam_rt)"),
              Row("thesis", "configs/lidar2d/dr_spaam_sim2d.py", (), "DR-SPAAM, thesis width")],
        metrics=("AP_0.5", "AP_0.3", "peak_F1_0.5", "EER_0.5"), seeds=(0, 1, 2), doc="benchmarks", scale=100.0,
        notes="Sim2DLaser, DROW preset (450 beams); test split, first 200 samples; DistanceAP by the "
              "reference definition of the DROW / DR-SPAAM evaluation. Every row uses the shared schedule of "
              "configs/lidar2d/_base_/sim2d_schedule.py (Adam 1e-3 decayed to 1e-5 over 600 iterations of "
              "batch 8, 800 training samples, 32-beam crops, dropout 0.1); the quarter width is channels "
              "16-16-32, 32-32-64, 64-64-128, 64-32. Val holds 5 sequences with 100 labelled persons in 100 "
              "frames, test 10 sequences with 612 in 200 (the dataset seed is fixed, so every row and seed sees "
              "the same scenes). AP pools the detections of all frames, so val's nearly empty frames, where "
              "only false positives can occur, pull its AP far below test's; rows are compared on test."),
}


def run_dir(root: str, row: Row, seed: int) -> str:
    return os.path.join(root, f"{row.id}_s{seed}")


def _config_in(work: str, row: Row) -> str:
    return os.path.join(work, os.path.basename(row.config))


def _read_log(work: str) -> List[dict]:
    path = os.path.join(work, "log.jsonl")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def _max_iters(work: str, row: Row) -> Optional[int]:
    from lidar3d.config import Config

    path = _config_in(work, row)
    cfg = Config.fromfile(path if os.path.exists(path) else os.path.join(REPO, row.config))
    if not os.path.exists(path):
        cfg.merge_from_dotlist(list(row.overrides))
    tc = cfg.get("train_cfg", {})
    return int(tc["max_iters"]) if not tc.get("by_epoch", True) else None


def train_seconds(log: List[dict]) -> float:
    """Training time of a run from its ``log.jsonl`` records: the median of its logged mean iteration
    times (one per LoggerHook interval; after a resume the re-logged interval wins) times its last
    logged iteration. The median keeps out the intervals in which the process stood paused or shared
    the machine, and validation is not in the logged times."""
    by_iter = {r["iter"]: r["time"] for r in log
               if r.get("mode") == "train" and isinstance(r.get("time"), (int, float))}
    return statistics.median(by_iter.values()) * max(by_iter) if by_iter else 0.0


def finished(work: str, row: Row) -> bool:
    n = _max_iters(work, row)
    return n is not None and os.path.exists(os.path.join(work, f"iter_{n}.pth"))


STOPPED_EXIT_CODES = (128 + 2, 128 + 15)   # tools/train.py after SIGINT / SIGTERM, latest.pth saved
STOPPED_MESSAGE = "zoo: stopped by a signal; each stopped run saved latest.pth, and the same command resumes it"


def train(row: Row, seed: int, work: str, threads: int = 1, extra_env: Optional[Dict[str, str]] = None) -> None:
    """Train (or resume) one run in a child process with ``threads`` torch threads and ``extra_env`` set."""
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads), **(extra_env or {})}
    cmd = [sys.executable, os.path.join(REPO, "tools", "train.py"), os.path.join(REPO, row.config),
           "--work-dir", work, "--resume", "--cfg-options", f"seed={seed}", *row.overrides]
    os.makedirs(work, exist_ok=True)
    commit_file = os.path.join(work, "zoo_train_commit.txt")
    if not os.path.exists(commit_file):   # a resumed run keeps the commit it started at
        with open(commit_file, "w") as f:
            f.write(_commit() + "\n")
    with open(os.path.join(work, "zoo_train_threads.txt"), "a") as f:   # one line per start or resume
        f.write(f"{threads}\n")
    with open(os.path.join(work, "zoo_train.out"), "a") as out:
        subprocess.run(cmd, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT, check=True)


def evaluate(family: Family, row: Row, seed: int, work: str) -> dict:
    """Metrics of the final checkpoint on val and test, the parameter count, iterations and wall time."""
    import torch
    from lidar3d.config import Config
    from lidar3d.engine import Runner
    from lidar3d.engine.checkpoint import load_model_weights

    torch.set_num_threads(1)
    n = _max_iters(work, row)
    ckpt = os.path.join(work, f"iter_{n}.pth")
    cfg = Config.fromfile(os.path.join(REPO, row.config))   # as trained: the config, the seed, the overrides
    cfg.merge_from_dotlist([f"seed={seed}", *row.overrides, *family.test_overrides])
    cfg.work_dir = os.path.join(work, "zoo_eval")
    runner = Runner.from_cfg(cfg, device="cpu")
    load_model_weights(runner.raw_model, ckpt, strict=True)
    out = dict(val=runner._evaluate(runner.build_eval_dataloader(runner._val_loader_cfg, "val_dataloader"),
                                    runner.build_evaluator(runner._val_evaluator_cfg, "val_evaluator")),
               test=runner.test())
    out.update(params=sum(p.numel() for p in runner.raw_model.parameters()), iterations=n,
               wall_seconds=train_seconds(_read_log(work)), checkpoint=os.path.relpath(ckpt, REPO))
    with open(os.path.join(work, "zoo_eval.json"), "w") as f:
        strict_json.dump(out, f, indent=1)
    return out


def _commit() -> str:
    return machine_info().get("commit", "")


def train_commit(work: str, known: str = "") -> str:
    """The commit a run was started at (recorded by ``train``). For a run without that file: ``known``
    (the commit its earlier records carry), else the current one."""
    path = os.path.join(work, "zoo_train_commit.txt")
    if os.path.exists(path):
        with open(path) as f:
            return f.read().strip()
    return known or _commit()


def train_threads_of(work: str) -> List[int]:
    """The torch threads a run trained with (recorded by ``train``), one entry per change: ``[2]`` for a run
    trained and resumed at 2 threads, ``[2, 1]`` for one resumed at 1; empty for a run without the file."""
    path = os.path.join(work, "zoo_train_threads.txt")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        starts = [int(line) for line in f if line.strip()]
    return [n for i, n in enumerate(starts) if i == 0 or n != starts[i - 1]]


def val_gain_last_fifth(log: List[dict], metric: str) -> Optional[float]:
    """How much the validation ``metric`` rose over a run's last fifth, from its ``log.jsonl`` records:
    its value at the final validation minus its value at the last validation at or before 4/5 of the
    final iteration (None without two such validations). Near zero on a run whose curve has flattened."""
    val = [r for r in log if r.get("mode") == "val" and isinstance(r.get(metric), (int, float))]
    if len(val) < 2:
        return None
    last = val[-1]
    before = [r for r in val[:-1] if r["iter"] <= 4 * last["iter"] / 5]
    return last[metric] - before[-1][metric] if before else None


def records_for(family_name: str, family: Family, row: Row, seed: int, ev: dict, commit: str = "",
                gain: Optional[float] = None, threads: Optional[List[int]] = None) -> List[dict]:
    """One record per split and metric; the headline val record also carries ``val_gain_last_fifth``.
    ``threads`` (``train_threads_of``) goes in as ``train_threads`` where known."""
    base = dict(family=family_name, row=row.name, config=row.config, overrides=list(row.overrides), seed=seed,
                iterations=ev["iterations"], wall_seconds=round(ev["wall_seconds"], 1), params=ev["params"],
                commit=commit or _commit())
    if threads:
        base["train_threads"] = list(threads)
    out = [dict(base, split=split, metric=k, value=v) for split in ("val", "test") for k, v in sorted(ev[split].items())]
    for r in out:
        if gain is not None and r["split"] == "val" and r["metric"] == family.metrics[0]:
            r["val_gain_last_fifth"] = gain
    return out


def run_key(family_name: str, row_name: str, seed: int) -> str:
    return f"{family_name}/{row_name}/s{seed}"


def curve_of(log: List[dict], metric: str) -> dict:
    """A run's learning curve from its ``log.jsonl`` records: ``train`` [iteration, training loss] per
    logged interval and ``val`` [iteration, ``metric``] per validation, in iteration order (after a
    resume the re-logged iteration wins), values to 4 significant digits."""
    def series(mode, key):
        by_iter = {r["iter"]: r[key] for r in log if r.get("mode") == mode and isinstance(r.get(key), (int, float))
                   and math.isfinite(r[key])}
        return [[i, float(f"{v:.4g}")] for i, v in sorted(by_iter.items())]

    return dict(train=series("train", "loss"), val=series("val", metric))


def _load_json(path: str, key: str, empty):
    if not os.path.exists(path):
        return empty
    with open(path) as f:
        return json.load(f)[key]


def _load_curves() -> Dict[str, dict]:
    return _load_json(CURVES, "curves", {})


def _save_curves(curves: Dict[str, dict]) -> None:
    """One run per line, so a rerun changes one line of the file."""
    lines = [f"{json.dumps(k)}: {strict_json.dumps(v)}" for k, v in sorted(curves.items())]
    write_text_atomic(CURVES, '{"curves": {\n' + ",\n".join(lines) + "\n}}\n")


def _load_records() -> List[dict]:
    return _load_json(RESULTS, "records", [])


def _save_records(records: List[dict]) -> None:
    records = sorted(records, key=lambda r: (r["family"], r["row"], r["seed"], r["split"], r["metric"]))
    write_text_atomic(RESULTS, strict_json.dumps(dict(records=records), indent=0) + "\n")


def _mean_std(values: Sequence[float]) -> str:
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return ""
    if len(values) == 1:
        return f"{values[0]:.1f}"
    return f"{statistics.mean(values):.1f} ± {statistics.stdev(values):.1f}"


def family_table(name: str, family: Family, records: List[dict]) -> str:
    """Markdown: one line per row with val and test mean ± sample std over seeds, and the seeds' values."""
    head = ["model", "config", "seeds", "params (M)", "iterations", "train min"]
    head += [f"val {m}" for m in family.metrics] + [f"test {m}" for m in family.metrics]
    head += [f"test {family.metrics[0]} per seed", f"val {family.metrics[0]} gain, last fifth"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in family.rows:
        recs = [r for r in records if r["family"] == name and r["row"] == row.name]
        seeds = sorted({r["seed"] for r in recs})
        if not seeds:
            continue
        def vals(split, metric):
            out = []
            for s in seeds:
                v = [r["value"] for r in recs if r["seed"] == s and r["split"] == split and r["metric"] == metric]
                out.append(v[0] * family.scale if v and v[0] is not None else None)
            return out
        one = [r for r in recs if r["split"] == "test"][0]
        wall = statistics.mean(r["wall_seconds"] for r in recs if r["split"] == "test" and r["metric"] == family.metrics[0])
        cfg = f"`{os.path.basename(row.config)}`" + "".join(f" `{o}`" for o in row.overrides)
        cells = [row.label or row.name, cfg, str(len(seeds)), f"{one['params'] / 1e6:.2f}", str(one["iterations"]),
                 f"{wall / 60:.0f}"]
        cells += [_mean_std(vals("val", m)) for m in family.metrics] + [_mean_std(vals("test", m)) for m in family.metrics]
        cells += [", ".join("" if v is None else f"{v:.1f}" for v in vals("test", family.metrics[0]))]
        gains = [r["val_gain_last_fifth"] * family.scale for r in recs if r.get("val_gain_last_fifth") is not None]
        cells += [_mean_std(gains)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def other_thread_runs(name: str, family: Family, records: List[dict]) -> str:
    """Prose naming the runs of ``name`` whose records say they trained with other than the family's
    ``train_threads`` (runs without a ``train_threads`` record trained with the family's)."""
    order = {row.name: i for i, row in enumerate(family.rows)}
    labels = {row.name: row.label or row.name for row in family.rows}
    seen = {}
    for r in records:
        threads = r.get("train_threads")
        if r["family"] == name and r["row"] in order and threads and threads != [family.train_threads]:
            seen[(r["row"], r["seed"])] = threads
    return "; ".join(f"{labels[row]} seed {seed} with {', then '.join(map(str, threads))} torch "
                     f"thread{'' if threads == [1] else 's'}"
                     for (row, seed), threads in sorted(seen.items(), key=lambda kv: (order[kv[0][0]], kv[0][1])))


def per_class_table(name: str, family: Family, records: List[dict], split: str = "test") -> str:
    prefix = family.per_class_prefix
    classes = sorted({r["metric"][len(prefix):] for r in records if r["family"] == name and r["metric"].startswith(prefix)},
                     key=lambda c: [r["metric"] for r in records].index(prefix + c))
    rows = [row for row in family.rows if any(r["row"] == row.name and r["family"] == name for r in records)]
    if not classes or not rows:
        return ""
    lines = ["| class | " + " | ".join(row.label or row.name for row in rows) + " |", "|---|" + "---|" * len(rows)]
    for c in classes:
        cells = []
        for row in rows:
            v = [r["value"] for r in records if r["family"] == name and r["row"] == row.name and r["split"] == split
                 and r["metric"] == prefix + c and r["value"] is not None]
            cells.append(f"{statistics.mean(v) * family.scale:.1f}" if v else "-")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure_path(name: str, figure: str = "") -> str:
    return os.path.join(IMG, f"zoo_{name}{'_' + figure if figure else ''}.png")


def plot_curves(name: str, family: Family, curves: Dict[str, dict], runs: Sequence[Tuple[str, int]],
                figure: str = "") -> Optional[str]:
    """Training loss and validation headline metric against iteration of ``runs`` ((row name, seed)
    pairs), one colour per row, from the stored ``curves``, to ``figure_path(name, figure)``. Returns
    the PNG's path, or None without drawing when a run has no stored curve and the PNG exists (it is
    kept, with a warning)."""
    path = figure_path(name, figure)
    lacking = [run_key(name, r, s) for r, s in runs if run_key(name, r, s) not in curves]
    if lacking and os.path.exists(path):
        print(f"zoo: {path} kept as it is: no stored curve for {', '.join(lacking)}", file=sys.stderr)
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = sorted({s for _, s in runs})
    fig, (ax_loss, ax_val) = plt.subplots(1, 2, figsize=(10, 4))
    drawn = False
    for i, row in enumerate(family.rows):
        labelled = False
        for s in sorted(s for r, s in runs if r == row.name):
            curve = curves.get(run_key(name, row.name, s))
            if not curve or not curve["train"]:
                continue
            drawn = True
            label = None if labelled else (row.label or row.name)
            labelled = True
            ax_loss.plot(*zip(*curve["train"]), color=f"C{i}", alpha=0.7, lw=1, label=label)
            if curve["val"]:
                ax_val.plot([it for it, _ in curve["val"]], [v * family.scale for _, v in curve["val"]], "o-",
                            color=f"C{i}", ms=3, lw=1, label=label)
    if not drawn:
        plt.close(fig)
        return None
    ax_loss.set_yscale("log")
    ax_loss.set_xlabel("iteration")
    ax_loss.set_ylabel("training loss")
    ax_val.set_xlabel("iteration")
    ax_val.set_ylabel(f"val {family.metrics[0]}" + (" (%)" if family.scale == 100 else ""))
    ax_val.legend(fontsize=7)
    fig.suptitle(family.title + f" (seeds {', '.join(map(str, seeds))})", fontsize=9)
    fig.tight_layout()
    os.makedirs(IMG, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_results(families: Dict[str, Family], records: List[dict], curves: Dict[str, dict]) -> None:
    """Tables and curves: ``families`` (those just run) and, in docs/model_zoo.md, every family with records;
    ``curves`` are the stored learning curves by ``run_key``."""
    from benchmarks.common import write_section

    zoo_md = os.path.join(REPO, "docs", "model_zoo.md")
    zoo_sections = []
    for name, family in FAMILIES.items():
        if not any(r["family"] == name for r in records) or (family.doc == "benchmarks" and name not in families):
            continue
        seeds = sorted({r["seed"] for r in records if r["family"] == name})
        runs = sorted({(r["row"], r["seed"]) for r in records if r["family"] == name})
        imgs = []
        figures = list(dict.fromkeys(row.figure for row in family.rows))
        for figure in figures:
            members = [row for row in family.rows if row.figure == figure]
            mine = [(r, s) for r, s in runs if r in {row.name for row in members}]
            img = plot_curves(name, family, curves, mine, figure) if mine and name in families else None
            if img is None and os.path.exists(figure_path(name, figure)):
                img = figure_path(name, figure)
            if img:
                shown = "; ".join(row.label for row in members)
                imgs.append((img, f"learning curves: {shown}" if len(figures) > 1 else "learning curves"))
        command = f"python tools/benchmark.py zoo --families {name} --seeds {','.join(map(str, seeds))}"
        run_options = f"--jobs 1 --train-threads {family.train_threads}" if family.train_threads > 1 else ""
        command += f" {run_options}" if run_options else ""
        body = family.notes + "\n\n" + family_table(name, family, records)
        if run_options:
            how = f"{family.train_threads} torch threads, each run alone on the machine (`{run_options}`)"
        else:
            how = ("one torch thread, two runs at a time on the 2-core machine, which trains 1.4-1.6x the "
                   "iterations per second of one two-thread run: docs/benchmarks.md, \"Two one-thread trainings "
                   "against one two-thread training\"")
        if family.train_env:
            how += ", in the environment `" + " ".join(f"{k}={v}" for k, v in family.train_env.items()) + "`"
        otherwise = other_thread_runs(name, family, records)
        if otherwise:
            how += "; trained with other thread counts, so their `train min` is not comparable: " + otherwise
        body += f"\nValues in {'%' if family.scale == 100 else 'units of the metric'}, mean ± sample standard " \
                f"deviation over the seeds; the final checkpoint of each run; `train min`: the training " \
                f"iterations' own time per run, the median logged time per iteration times the iterations, so " \
                f"neither validation nor the time a run stood paused counts ({how}); `gain, last fifth`: the " \
                f"validation metric at the end minus its value at the last validation at or before 4/5 of the " \
                f"iterations (near 0 where the curve has flattened; with a decaying learning rate it does not " \
                f"say whether a longer schedule would end higher).\n"
        if family.per_class_prefix:
            body += f"\nPer-class {family.per_class_prefix.rstrip('/')} on test (mean over seeds):\n\n" + \
                    per_class_table(name, family, records)
        for img, alt in imgs:
            body += f"\n![{name} {alt}](img/{os.path.basename(img)})\n"
        if family.doc == "benchmarks":
            write_section(family.title, body, command)
        else:
            zoo_sections.append(f"### {family.title}\n\nCommand: `{command}`\n\n{body}")
    missing = [f.title for n, f in FAMILIES.items() if f.doc != "benchmarks" and not any(r["family"] == n for r in records)]
    if zoo_sections and missing:
        zoo_sections.append("### Families without a finished run\n\n" + "\n".join(f"* {t}" for t in missing) + "\n")
    if zoo_sections:
        with open(zoo_md) as f:
            text = f.read()
        info = machine_info()
        results = ("## Results\n\n" f"Tables collected on {info['cpu']}, {info['cores']} cores, torch {info['torch']}, "
                   f"{time.strftime('%Y-%m-%d')} (runs of earlier days may have trained on another 2-core machine, "
                   "which moves `train min`); the commit of each run is in its record of the machine-readable "
                   "`docs/results/zoo.json`, the learning curves of the runs collected with their logs in "
                   "`docs/results/zoo_curves.json`. `python tools/benchmark.py zoo --families F [--rows R] "
                   "[--seeds S]` trains (or resumes) and evaluates any row and rewrites its records; `--collect` only "
                   "evaluates finished runs.\n\n" + "\n".join(zoo_sections))
        pattern = re.compile(r"^## Results\n.*?(?=^## |\Z)", re.S | re.M)
        text = pattern.sub(lambda m: results, text) if pattern.search(text) else text.rstrip() + "\n\n" + results
        write_text_atomic(zoo_md, text.rstrip() + "\n")


def add_arguments(parser) -> None:
    parser.add_argument("--families", default=",".join(FAMILIES), help=f"comma list of {sorted(FAMILIES)}")
    parser.add_argument("--rows", default="", help="comma list of row names (default: every row)")
    parser.add_argument("--seeds", default="", help="comma list (default: the family's seeds)")
    parser.add_argument("--jobs", type=int, default=2, help="runs trained at once (one torch thread each)")
    parser.add_argument("--train-threads", type=int, help="torch threads of each training run (default: the "
                        "family's, one for all but 3detr's two)")
    parser.add_argument("--work-root", default="work_dirs/zoo")
    parser.add_argument("--collect", action="store_true", help="do not train: evaluate and tabulate finished runs")
    parser.add_argument("--eval-one", nargs=3, metavar=("FAMILY", "ROW", "SEED"), help=argparse.SUPPRESS)


def _evaluate_in_child(name: str, row: Row, seed: int, root: str) -> dict:
    """Evaluate in a fresh one-thread process (a Runner seeds the global RNGs; runs evaluate in parallel)."""
    work = run_dir(root, row, seed)
    done = os.path.join(work, "zoo_eval.json")
    ckpt = os.path.join(work, f"iter_{_max_iters(work, row)}.pth")
    if os.path.exists(done) and os.path.getmtime(done) > os.path.getmtime(ckpt):
        with open(done) as f:
            return json.load(f)
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, os.path.join(REPO, "tools", "benchmark.py"), "zoo", "--threads", "1",
           "--work-root", root, "--eval-one", name, row.name, str(seed)]
    with open(os.path.join(work, "zoo_eval.out"), "w") as out:
        subprocess.run(cmd, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT, check=True)
    with open(os.path.join(work, "zoo_eval.json")) as f:
        return json.load(f)


def _select(args) -> List[Tuple[str, Family, Row, int]]:
    names = [n for n in args.families.split(",") if n]
    unknown = [n for n in names if n not in FAMILIES]
    if unknown:
        raise SystemExit(f"zoo: unknown families {unknown}; known: {sorted(FAMILIES)}")
    rows = set(r for r in args.rows.split(",") if r)
    out = []
    for n in names:
        fam = FAMILIES[n]
        seeds = [int(s) for s in args.seeds.split(",") if s] or list(fam.seeds)
        for row in fam.rows:
            if not rows or row.name in rows:
                out.extend((n, fam, row, s) for s in seeds)
    return out


def run(args) -> dict:
    root = os.path.join(REPO, args.work_root) if not os.path.isabs(args.work_root) else args.work_root
    if args.eval_one:
        name, row_name, seed = args.eval_one
        fam = FAMILIES[name]
        row = [r for r in fam.rows if r.name == row_name][0]
        return evaluate(fam, row, int(seed), run_dir(root, row, int(seed)))
    todo = _select(args)
    stopped = threading.Event()   # a training stopped by SIGINT / SIGTERM: start no further run

    def one(item):
        name, fam, row, seed = item
        work = run_dir(root, row, seed)
        if stopped.is_set():
            return item, None
        if not args.collect and not finished(work, row):
            try:
                train(row, seed, work, args.train_threads or fam.train_threads, fam.train_env)
            except subprocess.CalledProcessError as e:
                if e.returncode not in STOPPED_EXIT_CODES:
                    raise
                stopped.set()
        if not finished(work, row):
            return item, None
        return item, _evaluate_in_child(name, row, seed, root)

    pool = ThreadPoolExecutor(max_workers=max(1, args.jobs))
    try:
        done = list(pool.map(one, todo))
    except KeyboardInterrupt:     # Ctrl-C reaches the trainings too: wait while they save latest.pth
        stopped.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise SystemExit(STOPPED_MESSAGE)
    pool.shutdown()
    records, curves = _load_records(), _load_curves()
    for (name, fam, row, seed), ev in done:
        if ev is None:
            continue
        mine = lambda r: r["family"] == name and r["row"] == row.name and r["seed"] == seed  # noqa: E731
        known = next((r["commit"] for r in records if mine(r) and r.get("commit")), "")
        known_threads = next((r["train_threads"] for r in records if mine(r) and r.get("train_threads")), None)
        records = [r for r in records if not mine(r)]
        work = run_dir(root, row, seed)
        log = _read_log(work)
        if log:                                  # the log, not a cached zoo_eval.json, gives the time
            ev = dict(ev, wall_seconds=train_seconds(log))
            curves[run_key(name, row.name, seed)] = curve_of(log, fam.metrics[0])
        records += records_for(name, fam, row, seed, ev, train_commit(work, known),
                               val_gain_last_fifth(log, fam.metrics[0]), train_threads_of(work) or known_threads)
    if not args.no_write:
        _save_records(records)
        _save_curves(curves)
        write_results({n: FAMILIES[n] for n in {t[0] for t in todo}}, records, curves)
    if stopped.is_set():
        raise SystemExit(STOPPED_MESSAGE)
    return {f"{n}/{row.name}/s{s}": (ev or {}).get("test", "not finished") for (n, _, row, s), ev in done}
