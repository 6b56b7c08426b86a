"""A 2D laser scan with predicted person centres against the ground truth, coloured by the matching of
DistanceAP (a detection within the radius of a person is a true positive)."""
from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from .bev_laser2d import plot_laser2d_sample
from .figure import axes_for, finish
from .match_style import MATCHED_GT, add_legend, detection_colors, gt_colors


def plot_predictions_laser2d(sample: Dict[str, Any], det_centers: np.ndarray, det_scores: np.ndarray,
                             status: Dict[str, np.ndarray], radius: float = 0.5, path: Optional[str] = None,
                             ax=None, score_thr: float = 0.0, extent: float = 12.0, title: Optional[str] = None):
    """The scans of ``sample`` (x forward up, y left to the left), ground-truth persons as circles of the
    association ``radius`` (missed orange, matched grey dashed) and the kept detections as crosses (true
    positives green, false positives red, blue without ground truth). Writes a PNG at ``path``."""
    from matplotlib.patches import Circle

    ax, own = axes_for(ax, figsize=(7, 7))
    plot_laser2d_sample({k: v for k, v in sample.items() if k != "gt_centers"}, ax=ax, extent=extent, title=title)
    has_gt = "gt_centers" in sample
    gt = np.asarray(sample.get("gt_centers", np.zeros((0, 2))), dtype=np.float64).reshape(-1, 2)
    for c, color in zip(gt, gt_colors(status)):
        ax.add_patch(Circle((-c[1], c[0]), radius, fill=False, ec=color, lw=1.0 if color == MATCHED_GT else 1.4,
                            ls="--" if color == MATCHED_GT else "-"))
    det = np.asarray(det_centers, dtype=np.float64).reshape(-1, 2)
    keep = np.flatnonzero(np.asarray(status["keep"], dtype=bool))
    colors = np.asarray(detection_colors(status, has_gt), dtype=object)
    if len(keep):
        ax.scatter(-det[keep, 1], det[keep, 0], marker="x", c=list(colors[keep]), s=30, linewidths=1.4, zorder=3)
    if title is None:
        meta = sample.get("meta", {})
        tp = np.asarray(status["tp"], dtype=bool)[keep]
        missed = int((~np.asarray(status["gt_matched"], dtype=bool)).sum())
        counts = f"TP {int(tp.sum())}, FP {int((~tp).sum())}, missed {missed}" if has_gt else f"{len(keep)} detections"
        ax.set_title(f"{meta.get('dataset', '')} frame {meta.get('frame_id', '')}: {counts}", fontsize=9)
    add_legend(ax, has_gt, f"within {radius:g} m", score_thr)
    return finish(ax, own, path)
