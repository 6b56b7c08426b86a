"""The 2D-vs-3D person-detection study (thesis chapter 6) from collected frames (:mod:`.study_frames`).

:func:`run_study` computes, for DR-SPAAM (laser), CenterPoint (LiDAR) and their late fusion:

* table 6.1: AP_box, AP_BEV, AP_centroid under the default (>= 10 3D points) and 2D-visible (>= 5
  laser points within 0.5 m) settings;
* fig. 6.2: AP_centroid against the association radius;
* fig. 6.3: AP_centroid in sliding 2 m distance windows;
* fig. 6.4: AP_centroid by crowd size (other persons within 1.5 m);
* table 6.4: GT persons detected by both / only one / neither detector, each at its EER threshold;
* runtime per frame.

:func:`write_report` turns the result into a markdown report with PNG plots.
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ..evaluation.jrdb_metric import JRDBMetric
from .eer import detected_by_table, detected_mask, eer_threshold
from .late_fusion import Detections, LateFusion
from ..utils import strict_json
import time
from ..evaluation.jrdb_metric import group_sizes

SETTINGS = ("default", "2d_visible")


def add_fusion(frames: List[Dict[str, Any]], fusion: LateFusion, key: str = "fusion") -> None:
    """Fuse each frame's laser and LiDAR detections into ``frame[key]`` (timed in ``time_fusion``)."""
    for f in frames:
        t0 = time.perf_counter()
        out = fusion(Detections(f["laser"]["centers"], f["laser"]["scores"], f["laser"]["boxes"]),
                     Detections(f["lidar"]["centers"], f["lidar"]["scores"], f["lidar"]["boxes"]))
        f["time_fusion"] = time.perf_counter() - t0
        f[key] = dict(centers=out.centers.numpy().astype(np.float64), scores=out.scores.numpy().astype(np.float64),
                      boxes=out.boxes.numpy().astype(np.float64))


def evaluate(frames: List[Dict[str, Any]], det_key: str, **metric_kw) -> Dict[str, float]:
    """JRDBMetric over the frames for the detections under ``frame[det_key]``."""
    metric = JRDBMetric(**metric_kw)
    for f in frames:
        d = f[det_key]
        metric.process([dict(boxes_3d=d["boxes"].reshape(-1, 7), scores_3d=d["scores"])],
                       dict(gt_boxes=[f["gt"]], meta=[dict(gt_num_points=f["n3d"], gt_num_laser_points=f["n2d"])]))
    return metric.compute(metric.results)


def _gt_valid(f: Dict[str, Any], setting: str) -> np.ndarray:
    return f["n3d"] >= 10 if setting == "default" else f["n2d"] >= 5


def run_study(frames: List[Dict[str, Any]], names: Dict[str, str], radii: Sequence[float] = (0.1, 0.2, 0.3, 0.4, 0.5,
              0.6, 0.7, 0.8, 0.9, 1.0), distance_bins: Sequence[float] = tuple(range(0, 19)),
              crowd_bins: Sequence[int] = (0, 1, 2, 3, 4, 5)) -> Dict[str, Any]:
    """All tables and curves (module docstring). ``names``: {frame key: row name}, e.g.
    ``{'laser': 'DR-SPAAM', 'lidar': 'CenterPoint', 'fusion': 'Late fusion'}``."""
    res: Dict[str, Any] = dict(table_6_1={}, radius={}, distance={}, crowd={}, runtime_ms={}, names=dict(names),
                               radii=list(radii), distance_bins=list(distance_bins), crowd_bins=list(crowd_bins),
                               num_frames=len(frames))
    for key, name in names.items():
        main = evaluate(frames, key, distance_bins=distance_bins, crowd_bins=crowd_bins)
        res["table_6_1"][name] = {f"{kind}_{s}": main[f"jrdb/AP_{kind}_{s}"] for s in SETTINGS
                                  for kind in ("box", "bev", "centroid")}
        res["distance"][name] = {s: [main[f"jrdb/AP_centroid_{s}_dist_{d:g}-{d + 2:g}"] for d in distance_bins]
                                 for s in SETTINGS}
        res["crowd"][name] = {s: [main[f"jrdb/AP_centroid_{s}_group_{g}"] for g in crowd_bins] for s in SETTINGS}
        res["radius"][name] = {s: [] for s in SETTINGS}
        for r in radii:
            m = evaluate(frames, key, kinds=("centroid",), centroid_radius=r)
            for s in SETTINGS:
                res["radius"][name][s].append(m[f"jrdb/AP_centroid_{s}"])
        tkey = {"laser": "time_laser", "lidar": "time_lidar"}.get(key)
        if tkey:
            res["runtime_ms"][name] = 1000 * float(np.median([f[tkey] for f in frames]))
    if "fusion" in names and "time_fusion" in frames[0]:
        res["runtime_ms"][names["fusion"]] = (res["runtime_ms"].get(names.get("laser"), 0.0)
                                              + res["runtime_ms"].get(names.get("lidar"), 0.0)
                                              + 1000 * float(np.median([f["time_fusion"] for f in frames])))
    res["num_gt"] = {s: int(sum(_gt_valid(f, s).sum() for f in frames)) for s in SETTINGS}
    res["crowd_num_gt"] = {s: [int(evaluate_count(frames, s, g)) for g in crowd_bins] for s in SETTINGS}
    res["table_6_4"] = {}
    pair = [k for k in ("laser", "lidar") if k in names]
    for s in SETTINGS:
        thr, hits = {}, {}
        counted = [_gt_valid(f, s) for f in frames]
        for key in pair:
            thr[names[key]] = eer_threshold([f[key]["centers"] for f in frames], [f[key]["scores"] for f in frames],
                                            [f["gt"][:, :2] for f in frames], gt_counted=counted)
            # matched against every GT (a detection of an uncounted person is not a miss), read on the counted
            hits[names[key]] = [detected_mask(f[key]["centers"], f[key]["scores"], f["gt"][:, :2], thr[names[key]])[k]
                                for f, k in zip(frames, counted)]
        res["table_6_4"][s] = dict(thresholds=thr, **(detected_by_table(hits) if len(pair) == 2 else {}))
    return res


def evaluate_count(frames, setting: str, group: int) -> int:
    n = 0
    for f in frames:
        if len(f["gt"]):
            n += int((_gt_valid(f, setting) & (group_sizes(f["gt"]) == group)).sum())
    return n


def _fmt(v: float) -> str:
    return "n/a" if v is None or v != v else f"{100 * v:.1f}"


def plot_study(res: Dict[str, Any], out_dir: str, prefix: str = "study_") -> Dict[str, str]:
    """PNG plots of figs. 6.2-6.4 into ``out_dir``; returns {figure: path}."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    paths = {}
    styles = {"default": "-", "2d_visible": "--"}
    for fig_key, xs, xlabel, title in (("radius", res["radii"], "association radius (m)", "AP_centroid vs radius"),
                                       ("distance", [d + 1 for d in res["distance_bins"]], "distance (m, 2 m window centre)",
                                        "AP_centroid by distance"),
                                       ("crowd", res["crowd_bins"], "other persons within 1.5 m", "AP_centroid by crowd size")):
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, curves in res[fig_key].items():
            for s, ys in curves.items():
                ax.plot(xs, [100 * y if y == y else np.nan for y in ys], styles[s], marker="o", ms=3,
                        label=f"{name} ({s})")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("AP_centroid (%)")
        ax.set_title(title)
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = os.path.join(out_dir, f"{prefix}{fig_key}.png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths[fig_key] = path
    return paths


def report_markdown(res: Dict[str, Any], plots: Dict[str, str], rel_to: str, title: str) -> str:
    """Markdown tables (6.1, 6.4, runtime) and links to the plots (paths relative to ``rel_to``)."""
    lines = [f"# {title}", "", f"{res['num_frames']} frames; GT persons: default {res['num_gt']['default']}, "
             f"2D-visible {res['num_gt']['2d_visible']}.", "",
             "## AP in % (table 6.1)", "", "| detector | AP_box | AP_BEV | AP_centroid | AP_box (2D vis.) | AP_BEV (2D vis.) "
             "| AP_centroid (2D vis.) |", "|---|---:|---:|---:|---:|---:|---:|"]
    for name, row in res["table_6_1"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(row[f"{k}_{s}"]) for s in SETTINGS
                                                 for k in ("box", "bev", "centroid")) + " |")
    lines += ["", "## Detected by both / one / none at each detector's EER threshold (table 6.4, % of GT)", ""]
    for s, t in res["table_6_4"].items():
        thr = ", ".join(f"{n} {v:.3f}" for n, v in t["thresholds"].items())
        cells = {k: v for k, v in t.items() if k not in ("thresholds", "num_gt")}
        lines += [f"**{s}** ({int(t.get('num_gt', 0))} GT; thresholds: {thr})", "",
                  "| " + " | ".join(cells) + " |", "|" + "---:|" * len(cells),
                  "| " + " | ".join(_fmt(v) for v in cells.values()) + " |", ""]
    lines += ["## Runtime", "", "| detector | ms / frame (median) |", "|---|---:|"]
    lines += [f"| {n} | {v:.1f} |" for n, v in res["runtime_ms"].items()]
    lines += ["", "## Figures", ""]
    for key, path in plots.items():
        lines.append(f"![{key}]({os.path.relpath(path, rel_to)})")
    crowd = ", ".join(f"{g}: {n}" for g, n in zip(res["crowd_bins"], res["crowd_num_gt"]["default"]))
    lines += ["", f"GT per crowd size (default setting): {crowd}.", ""]
    return "\n".join(lines)


def write_report(res: Dict[str, Any], out_dir: str, title: str = "2D vs 3D person detection",
                 img_dir: Optional[str] = None, prefix: str = "study_") -> Dict[str, str]:
    """``out_dir/report.md``, ``out_dir/results.json`` and the PNGs (in ``img_dir`` or ``out_dir``)."""
    os.makedirs(out_dir, exist_ok=True)
    plots = plot_study(res, img_dir or out_dir, prefix)
    md = report_markdown(res, plots, out_dir, title)
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(md)
    with open(os.path.join(out_dir, "results.json"), "w") as f:
        strict_json.dump(res, f, indent=1)
    return dict(report=os.path.join(out_dir, "report.md"), results=os.path.join(out_dir, "results.json"), **plots)
