"""Synthetic worlds: generation speed per scan / scene / room, and the quality bar (jump-distance
baseline vs a trained DROW, T = 1, AP_0.5 on Sim2DLaser's DROW preset).

    python tools/benchmark.py synthetic                      # speed + quality (trains DROW)
    python tools/benchmark.py synthetic --part speed
    python tools/benchmark.py synthetic --part quality --drow-checkpoint work_dirs/drow/latest.pth

Generation is timed single-threaded (torch threads = 1; numpy here does no multi-threaded work), as
medians over many items. The baseline's two thresholds are tuned on the train split, then both
detectors are scored on the same test frames with the DistanceAP metric.
"""
from __future__ import annotations

import itertools
import os
import time

import torch

from benchmarks.common import REPO, markdown_table, median_time, write_section

TITLE = "Synthetic worlds"


def add_arguments(p):
    p.add_argument("--part", choices=["speed", "quality", "all"], default="all")
    p.add_argument("--eval-samples", type=int, default=400, help="test frames for the quality bar")
    p.add_argument("--tune-samples", type=int, default=200, help="train frames to tune the jump baseline")
    p.add_argument("--drow-config", default=os.path.join(REPO, "configs/lidar2d/drow_t1_sim2d.py"))
    p.add_argument("--drow-checkpoint", default=None, help="evaluate these weights instead of training")
    p.add_argument("--drow-iters", type=int, default=1500, help="training iterations when no checkpoint")
    p.add_argument("--drow-options", nargs="*", default=[], metavar="KEY=VALUE",
                   help="config overrides for the DROW run, e.g. model.channels=...")
    p.add_argument("--work-dir", default=os.path.join(REPO, "work_dirs/bench_synthetic_drow"))
    p.add_argument("--splits", nargs="+", default=["val", "test"], help="splits to score both detectors on")
    p.add_argument("--note", default="", help="free text appended to the docs section (e.g. checkpoint provenance)")


def _speed():
    from lidar3d.datasets.synthetic import Sim2DLaser, Sim3DLidar, SimRooms
    from lidar3d.datasets.synthetic.sim2d_laser import HISTORY_STEPS

    torch.set_num_threads(1)
    rows = []
    for preset in ("drow", "jrdb"):
        ds = Sim2DLaser(preset=preset, num_samples=1000, seq_len=100, cache_size=4)
        ds.scene(0)
        steps = iter(range(HISTORY_STEPS, HISTORY_STEPS + 100))
        t_scan = median_time(lambda: ds.scan(0, next(steps)), repeat=60, warmup=5)
        seqs = iter(range(1, 100))
        t_seq = median_time(lambda: ds._make_scene(next(seqs)), repeat=5, warmup=1)
        rows.append(dict(world=f"Sim2DLaser {preset}", item="one scan (ray cast + noise)", ms=1e3 * t_scan,
                         target_ms=5.0, note=f"{ds.sensor['num_beams']} beams"))
        rows.append(dict(world=f"Sim2DLaser {preset}", item="simulate a 140-step sequence (once per sequence)",
                         ms=1e3 * t_seq, target_ms=None, note="cached"))
    for preset in ("jrdb", "nuscenes"):
        ds = Sim3DLidar(preset=preset, num_samples=100, seq_len=10, cache_size=0)
        idx = iter(range(0, 100, 10))  # each sample a new sequence: world + scene, nothing cached
        t = median_time(lambda: ds[next(idx)], repeat=5, warmup=1)
        ds2 = Sim3DLidar(preset=preset, num_samples=100, seq_len=50)
        ds2[0]
        idx2 = iter(range(1, 50))
        t2 = median_time(lambda: ds2[next(idx2)], repeat=5, warmup=1)
        n = len(ds2[0]["points"])
        rows.append(dict(world=f"Sim3DLidar {preset}", item="one scene, new sequence", ms=1e3 * t, target_ms=500.0,
                         note=f"~{n} points, LiDAR + 2D laser + camera"))
        rows.append(dict(world=f"Sim3DLidar {preset}", item="one scene, cached sequence", ms=1e3 * t2,
                         target_ms=500.0, note=""))
    ds = SimRooms(num_samples=100, num_points=40000)
    idx = iter(range(100))
    t = median_time(lambda: ds[next(idx)], repeat=7, warmup=1)
    rows.append(dict(world="SimRooms", item="one room", ms=1e3 * t, target_ms=None, note="40000 points"))
    return rows


def _eval(model, samples, batch_size=32):
    from lidar3d.datasets.collate import collate
    from lidar3d.evaluation.ap_2d import DistanceAP

    metric = DistanceAP(radii=(0.3, 0.5))
    model.eval()
    t0 = time.perf_counter()
    with torch.no_grad():
        for i in range(0, len(samples), batch_size):
            batch = collate(samples[i:i + batch_size])
            metric.process(model.predict(batch), batch)
    dt = (time.perf_counter() - t0) / len(samples)
    res = metric.compute(metric.results)
    return res, dt


def _quality(args):
    from lidar3d.config import Config
    from lidar3d.datasets.synthetic import Sim2DLaser
    from lidar3d.models.lidar2d import JumpDistanceDetector
    from lidar3d.registry import DATASETS, MODELS, build

    cfg = Config.fromfile(args.drow_config)
    cfg.merge_from_dotlist(list(args.drow_options), allow_new=True)
    test_cfg = (cfg.get("test_dataloader") or cfg["val_dataloader"])["dataset"]
    test_cfg = test_cfg.to_dict() if hasattr(test_cfg, "to_dict") else dict(test_cfg)
    test_cfg.update(num_samples=args.eval_samples, num_scans=1)
    if test_cfg.get("type") != "Sim2DLaser" or test_cfg.get("preset", "drow") != "drow":
        raise SystemExit(f"{args.drow_config}: the quality bar needs a Sim2DLaser DROW-preset test set")
    eval_sets = {}
    for split in args.splits:
        ds = build(dict(test_cfg, split=split), DATASETS)
        eval_sets[split] = [ds[i] for i in range(len(ds))]
    tune = Sim2DLaser(**{k: v for k, v in test_cfg.items() if k not in ("type", "split", "num_samples")},
                      split="train", num_samples=args.tune_samples)
    tune_samples = [tune[i] for i in range(len(tune))]

    best = None
    for jump, width, single in itertools.product((0.1, 0.15, 0.25), (0.2, 0.3), (0.2, 0.4, 0.8)):
        params = dict(jump_dist=jump, max_width=width, single_score=single)
        ap = _eval(JumpDistanceDetector(**params), tune_samples)[0]["AP_0.5"]
        if best is None or ap > best[0]:
            best = (ap, params)
    rows = []
    for split, samples in eval_sets.items():
        res, dt = _eval(JumpDistanceDetector(**best[1]), samples)
        rows.append(dict(detector="jump-distance baseline", split=split,
                         **{k: res[k] for k in ("AP_0.3", "AP_0.5", "peak_F1_0.5")}, ms_per_scan=1e3 * dt,
                         notes=f"tuned on {len(tune)} train frames: {best[1]}"))

    model_cfg = cfg["model"].to_dict() if hasattr(cfg["model"], "to_dict") else dict(cfg["model"])
    if args.drow_checkpoint:
        from lidar3d.engine.checkpoint import load_model_weights
        model = build(model_cfg, MODELS)
        load_model_weights(model, args.drow_checkpoint)
        how = f"checkpoint {os.path.relpath(args.drow_checkpoint, REPO)}"
    else:
        from lidar3d.engine import Runner
        cfg.merge_from_dotlist([f"train_cfg.max_iters={args.drow_iters}", f"train_cfg.val_interval={args.drow_iters + 1}",
                                f"default_hooks.checkpoint.interval={args.drow_iters}", f"work_dir={args.work_dir}"])
        runner = Runner.from_cfg(cfg)
        t0 = time.perf_counter()
        model = runner.train()
        model = getattr(model, "module", model)
        bs = cfg["train_dataloader"]["batch_size"]
        how = (f"trained here: {args.drow_iters} iterations x batch {bs} in {(time.perf_counter() - t0) / 60:.1f} min "
               f"({os.path.relpath(args.drow_config, REPO)})")
    for split, samples in eval_sets.items():
        res, dt = _eval(model.cpu(), samples)
        rows.append(dict(detector="DROW (T = 1)", split=split, **{k: res[k] for k in ("AP_0.3", "AP_0.5", "peak_F1_0.5")},
                         ms_per_scan=1e3 * dt, notes=how))
    info = {f"{split}_frames": len(v) for split, v in eval_sets.items()}
    info.update({f"{split}_persons": sum(len(x["gt_centers"]) for x in v) for split, v in eval_sets.items()})
    return rows, info


def run(args):
    out = {}
    body = ""
    if args.part in ("speed", "all"):
        rows = _speed()
        out["speed"] = rows
        body += ("### Generation speed (1 thread)\n\n"
                 + markdown_table(rows, ["world", "item", "ms", "target_ms", "note"]) + "\n")
    if args.part in ("quality", "all"):
        rows, info = _quality(args)
        out["quality"] = rows
        out.update(info)
        sets = ", ".join(f"{sp}: {info[sp + '_frames']} frames, {info[sp + '_persons']} visible persons"
                         for sp in args.splits)
        body += (f"### Quality bar: Sim2DLaser DROW preset, AP at 0.3 / 0.5 m ({sets})\n\n"
                 + markdown_table(rows, ["detector", "split", "AP_0.3", "AP_0.5", "peak_F1_0.5", "ms_per_scan", "notes"])
                 + "\n")
        if args.note:
            body += args.note + "\n\n"
    if not args.no_write and body:
        cmd = "python tools/benchmark.py synthetic --part " + args.part
        if args.part != "speed":
            cmd += (f" --eval-samples {args.eval_samples} --splits {' '.join(args.splits)}"
                    + (f" --drow-checkpoint {args.drow_checkpoint}" if args.drow_checkpoint else f" --drow-iters {args.drow_iters}")
                    + (" --drow-options " + " ".join(args.drow_options) if args.drow_options else ""))
        write_section(TITLE, body + "The machine was shared with other jobs while this ran; timings are indicative.\n", cmd)
    return out
