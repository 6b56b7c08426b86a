"""Bird's-eye view of predicted 3D boxes against the ground truth, coloured by the metric's matching."""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence

import numpy as np

from .bev_points import box_corners_bev, plot_points_bev
from .figure import axes_for, finish
from .match_style import MATCHED_GT, add_legend, detection_colors, gt_colors


def _draw_box(ax, corners: np.ndarray, color: str, lw: float, ls: str = "-") -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=lw, ls=ls))
    front = corners[[0, 3]].mean(0)  # +x face: shows the heading
    ax.plot([corners.mean(0)[0], front[0]], [corners.mean(0)[1], front[1]], c=color, lw=lw * 0.7, ls=ls)


def plot_predictions_bev(sample: Dict[str, Any], det_boxes: np.ndarray, det_scores: np.ndarray,
                         status: Dict[str, np.ndarray], path: Optional[str] = None, ax=None,
                         class_names: Optional[Sequence[str]] = None, det_labels: Optional[np.ndarray] = None,
                         rule_text: str = "", score_thr: float = 0.0, extent: Optional[float] = None,
                         title: Optional[str] = None):
    """Top view of ``points`` with ground truth (``gt_boxes``: missed orange, matched grey dashed) and the
    kept detections ``det_boxes [D, 7+]`` (``status['keep']``): true positives green, false positives
    red, or blue when the sample has no ground truth; scores printed next to them. Writes a PNG at ``path``."""
    ax, own = axes_for(ax, figsize=(8, 8))
    points_only = {k: v for k, v in sample.items() if k not in ("gt_boxes", "gt_labels")}
    plot_points_bev(points_only, ax=ax, extent=extent, color_by="height", point_size=0.6, title=title or "")
    has_gt = "gt_boxes" in sample
    gt = np.asarray(sample.get("gt_boxes", np.zeros((0, 7))), dtype=np.float64)
    gt = gt.reshape(-1, gt.shape[-1] if gt.ndim == 2 else 7)[:, :7]
    for corners, color in zip(box_corners_bev(gt), gt_colors(status)):
        _draw_box(ax, corners, color, lw=1.2 if color != MATCHED_GT else 1.0, ls="--" if color == MATCHED_GT else "-")
    boxes = np.asarray(det_boxes, dtype=np.float64)
    boxes = boxes.reshape(len(det_scores), -1)[:, :7] if len(det_scores) else np.zeros((0, 7))
    keep = np.asarray(status["keep"], dtype=bool)
    colors = detection_colors(status, has_gt)
    for i in np.flatnonzero(keep):
        corners = box_corners_bev(boxes[i:i + 1])[0]
        _draw_box(ax, corners, colors[i], lw=1.3)
        name = ""
        if class_names is not None and det_labels is not None and len(class_names) > 1:
            name = f"{class_names[int(det_labels[i])]} "
        ax.text(corners[:, 0].max(), corners[:, 1].max(), f"{name}{float(det_scores[i]):.2f}", fontsize=5,
                color=colors[i])
    if title is None:
        meta = sample.get("meta", {})
        n_tp, n_fp = int((keep & status["tp"]).sum()), int((keep & ~status["tp"]).sum())
        n_miss = int((~np.asarray(status["gt_matched"], dtype=bool)).sum())
        counts = f"TP {n_tp}, FP {n_fp}, missed {n_miss}" if has_gt else f"{int(keep.sum())} predictions"
        ax.set_title(f"{meta.get('dataset', '')} frame {meta.get('frame_id', '')}: {counts}", fontsize=9)
    add_legend(ax, has_gt, rule_text, score_thr)
    return finish(ax, own, path)
