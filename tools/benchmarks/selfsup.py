"""Self-supervised 2D laser (thesis ch. 5) and the 2D-vs-3D study (ch. 6) on the synthetic paired world.

Collects the documented run of ``work_dirs/selfsup_run/run_all.sh`` (trained checkpoints, pseudo-label
files, online fine-tuning histories, the study's results.json), evaluates every DROW checkpoint on the
same held-out frames, and writes the section of docs/benchmarks.md.

    python tools/benchmark.py selfsup [--run-dir work_dirs/selfsup_run] [--test-frames 60]
"""
from __future__ import annotations

import json
import os
from typing import Dict

DOCS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs")
SECTION = "Self-supervised 2D laser and the 2D-vs-3D study (synthetic paired world)"
ROWS = [("untrained", None, "configs/study/drow_small_sim3d_gt.py"),
        ("pretrained on Sim2DLaser (other world)", "drow_pretrain", "configs/study/drow_small_sim2d_pretrain.py"),
        ("annotations", "drow_gt", "configs/study/drow_small_sim3d_gt.py"),
        ("pseudo-labels, BCE", "drow_pseudo", "configs/study/drow_small_sim3d_pseudo.py"),
        ("pseudo-labels, PHCE", "drow_pseudo_phce", "configs/study/drow_small_sim3d_pseudo_phce.py"),
        ("pseudo-labels, PHCE + mixup", "drow_pseudo_phce_mixup", "configs/study/drow_small_sim3d_pseudo_phce_mixup.py")]


def add_arguments(parser) -> None:
    parser.add_argument("--run-dir", default="work_dirs/selfsup_run")
    parser.add_argument("--test-frames", type=int, default=60)
    parser.add_argument("--no-write", action="store_true")


def _evaluate(rows, run_dir: str, n: int) -> Dict[str, Dict[str, float]]:
    import torch
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate
    from lidar3d.engine.checkpoint import load_model_weights
    from lidar3d.registry import DATASETS, METRICS, MODELS, build

    test = build(dict(type='CachedDataset', dataset=dict(type='Sim3DLidar', preset='jrdb', classes=['pedestrian'],
                                                         seq_len=40, label_every=2, num_scans=1, split='test',
                                                         num_samples=n, seed=0, label_filter='visible')), DATASETS)
    frames = [test[i] for i in range(len(test))]
    out = {}
    for name, work, cfg_path in rows:
        ckpt = os.path.join(run_dir, work, "latest.pth") if work else None
        if work and not os.path.exists(ckpt):
            continue
        torch.manual_seed(0)
        model = build(Config.fromfile(cfg_path).model.to_dict(), MODELS)
        if ckpt:
            load_model_weights(model, ckpt, strict=True)
        model.eval()
        metric = build(dict(type='DistanceAP', radii=(0.3, 0.5)), METRICS)
        with torch.no_grad():
            for i in range(0, len(frames), 8):
                batch = collate(frames[i:i + 8])
                metric.process(model.predict(batch), batch)
        out[name] = metric.compute(metric.results)
    return out


def _plot_online(hist, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for tag, h in hist.items():
        ax.plot([e["updates"] for e in h["history"]], [100 * e["AP_0.5"] for e in h["history"]], marker="o", ms=3,
                label=f"{'replay buffer' if h['replay'] else 'last 8 frames'}, lr {h['lr']:g}")
    ax.set_xlabel("updates (batch 8)")
    ax.set_ylabel("AP_0.5 (%) on held-out frames")
    ax.set_title("Online fine-tuning on pseudo-labels")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args) -> dict:
    run_dir = args.run_dir
    res: Dict[str, object] = {}
    lines = ["Synthetic paired world: Sim3DLidar, JRDB-like preset (360° 1091-beam laser at 0.35 m, two 16-beam "
             "LiDARs, a 752×480 front camera with a simulated noisy person detector). CPU-sized models, short "
             "schedules, a 2-core machine shared with other jobs: these numbers show the pipeline works and "
             "how the variants compare at this scale, not the thesis's accuracy. The full list of commands "
             "(trainings of the configs in `configs/study/` into `work_dirs/selfsup_run/<name>`, then "
             "`tools/finetune_online.py` and `tools/compare_2d_3d.py`) is in docs/selfsup.md, \"Reproducing the "
             "documented run\".", ""]
    # table 5.2: pseudo-label accuracy
    lab = {}
    for src in ("detections", "annotations"):
        p = os.path.join(run_dir, "labels", f"drow_small_sim3d_pseudo_train_{src}.json")
        if os.path.exists(p):
            lab[src] = json.load(open(p))["stats"]
    if lab:
        lines += ["### Pseudo-label accuracy (thesis table 5.2), 80 training frames", "",
                  "`python tools/pseudo_label.py configs/study/drow_small_sim3d_pseudo.py --source {detections,annotations} --plot docs/img/selfsup_label_distances_{detections,annotations}.png`", "",
                  "| boxes | image boxes | kept boxes | pseudo-labels | TPR | TNR |", "|---|---:|---:|---:|---:|---:|"]
        for src, s in lab.items():
            lines.append(f"| {src} | {s['image_boxes']} | {s['kept_boxes']} | {s['pseudo_labels']} | "
                         f"{100 * s['TPR']:.1f} | {100 * s['TNR']:.1f} |")
        lines.append("")
        plots = [src for src in lab if os.path.exists(os.path.join(DOCS, "img", f"selfsup_label_distances_{src}.png"))]
        if plots:
            lines += ["Distance distribution of the pseudo-labels against the annotations the laser sees (>= 5 beams "
                      "within 0.5 m) inside the camera's view (thesis fig. 5.3; `--plot` of the same commands):", ""]
            lines += [f"![label distances, {src} boxes](img/selfsup_label_distances_{src}.png)" for src in plots] + [""]
    res["labels"] = lab
    # table 5.3 / 5.5: DROW trained on annotations vs pseudo-labels
    ap = _evaluate(ROWS, run_dir, args.test_frames)
    res["ap"] = ap
    lines += ["### DROW (small) trained on annotations vs pseudo-labels (thesis tables 5.3 / 5.5)", "",
              f"200 iterations of batch 8 on 80 cached training frames (`python tools/train.py configs/study/drow_small_sim3d_*.py`), "
              f"distance AP on {args.test_frames} held-out test frames (persons with >= 5 laser points within 0.5 m):", "",
              "| supervision | AP_0.3 | AP_0.5 |", "|---|---:|---:|"]
    for name, m in ap.items():
        lines.append(f"| {name} | {100 * m['AP_0.3']:.1f} | {100 * m['AP_0.5']:.1f} |")
    lines.append("")
    # online fine-tuning
    hist = {}
    for fname in sorted(os.listdir(run_dir)) if os.path.isdir(run_dir) else []:
        if fname.startswith("online_") and fname.endswith(".json"):
            hist[fname[len("online_"):-len(".json")]] = json.load(open(os.path.join(run_dir, fname)))
    if hist:
        lines += ["### Online fine-tuning (thesis 5.5.4)", "",
                  "From the Sim2DLaser-pretrained DROW, streaming the Sim3DLidar training frames in order, pseudo-labels "
                  "made on the fly, PHCE, Adam, one update of batch 8 per labelled frame: `python tools/finetune_online.py "
                  "configs/study/drow_small_sim3d_pseudo_phce.py --checkpoint work_dirs/selfsup_run/drow_pretrain/latest.pth "
                  "--lr 5e-4 --batch-size 8 --eval-every 10 --max-eval-frames 40 [--no-replay]`; AP_0.5 on 40 held-out "
                  "frames. The tool's default lr is the thesis's 5e-5; these "
                  "runs use 5e-4, since 80 updates are few for 5e-5.", ""]
        for tag, h in hist.items():
            pts = ", ".join(f"{e['updates']}: {100 * e['AP_0.5']:.1f}" for e in h["history"])
            lines.append(f"* {'replay buffer' if h['replay'] else 'last 8 frames (no replay)'}, lr {h['lr']:g}, "
                         f"{h['labelled']} labelled of {h['frames']} streamed frames (updates: AP_0.5) — {pts}")
        lines.append("")
    res["online"] = {k: v["history"] for k, v in hist.items()}
    if hist and not args.no_write:
        _plot_online(hist, os.path.join(DOCS, "img", "selfsup_online.png"))
        lines += ["![online fine-tuning](img/selfsup_online.png)", ""]
    # study
    p = os.path.join(run_dir, "study", "report.md")
    if os.path.exists(p):
        body = open(p).read().split("\n", 1)[1]
        body = body.replace("## ", "#### ").split("#### Figures")[0]
        lines += ["### 2D vs 3D study (thesis chapter 6)", "",
                  "`python tools/compare_2d_3d.py configs/study/compare_sim3d_jrdb.py --laser-checkpoint "
                  "work_dirs/selfsup_run/dr_spaam_gt/latest.pth --lidar-checkpoint work_dirs/selfsup_run/cp/latest.pth "
                  "--out-dir work_dirs/selfsup_run/study --img-dir docs/img` (plots in docs/study_2d_vs_3d.md)", body]
        res["study"] = json.load(open(os.path.join(run_dir, "study", "results.json")))["table_6_1"]
    if not args.no_write:
        from benchmarks.common import write_section
        write_section(SECTION, "\n".join(lines), "python tools/benchmark.py selfsup")
    return res
