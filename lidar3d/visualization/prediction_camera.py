"""Predicted and ground-truth 3D boxes drawn as wireframes on a sample's camera image (or, without an
image file, on the LiDAR points projected into it), coloured by the metric's matching."""
from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from .figure import axes_for, finish
from .match_style import add_legend, detection_colors, gt_colors
from .sample_camera import SampleCamera
from ..datasets.synthetic.pinhole_camera import box_corners_3d

# the 12 edges of box_corners_3d's corner order (index = 4 ix + 2 iy + iz): corners differing in one bit
EDGES = [(i, i | b) for b in (1, 2, 4) for i in range(8) if not i & b]


def _draw_wireframes(ax, camera: SampleCamera, boxes: np.ndarray, colors, lw: float, ls: str = "-") -> None:
    if len(boxes) == 0:
        return
    corners = box_corners_3d(np.asarray(boxes, dtype=np.float64)[:, :7])              # [M, 8, 3]
    uv, front = camera.project(corners.reshape(-1, 3))
    uv, front = uv.reshape(-1, 8, 2), front.reshape(-1, 8)
    w = camera.size[0]
    for m in range(len(boxes)):
        if not front[m].all():
            continue
        if camera.kind == "jrdb_stitched" and np.ptp(uv[m, :, 0]) > w / 2:
            continue  # the box straddles the panorama's seam (straight behind the robot)
        for a, b in EDGES:
            ax.plot(uv[m, [a, b], 0], uv[m, [a, b], 1], c=colors[m], lw=lw, ls=ls)


def plot_predictions_camera(sample: Dict[str, Any], camera: SampleCamera, det_boxes: np.ndarray,
                            det_scores: np.ndarray, status: Dict[str, np.ndarray], path: Optional[str] = None,
                            ax=None, rule_text: str = "", score_thr: float = 0.0, title: Optional[str] = None):
    """The camera view of :func:`.prediction_bev.plot_predictions_bev`: the image (or the LiDAR points in
    it, coloured by depth), ground truth (missed orange, matched grey dashed), kept detections (true
    positives green, false positives red, blue without ground truth). Writes a PNG at ``path``."""
    import matplotlib.pyplot as plt

    w, h = camera.size
    fig_w = 16.0 if w > 5 * h else 10.0                       # the JRDB panorama is 3760 x 480
    ax, own = axes_for(ax, figsize=(fig_w, fig_w * h / w + 0.8))
    if camera.image_path is not None:
        ax.imshow(plt.imread(camera.image_path), extent=(0, w, h, 0))
    else:
        ax.set_facecolor("0.12")
        pts = np.asarray(sample["points"], dtype=np.float64)[:, :3]
        uv, front = camera.project(pts)
        inside = front & (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        ax.scatter(uv[inside, 0], uv[inside, 1], c=np.log(np.maximum(camera.depth(pts[inside]), 0.3)),
                   cmap="turbo_r", s=1, linewidths=0)
    has_gt = "gt_boxes" in sample
    gt = np.asarray(sample.get("gt_boxes", np.zeros((0, 7))), dtype=np.float64)
    gt = gt.reshape(-1, gt.shape[-1] if gt.ndim == 2 else 7)
    gcol = gt_colors(status)
    for matched in (True, False):   # missed boxes on top
        sel = np.flatnonzero(np.asarray(status["gt_matched"], dtype=bool) == matched)
        _draw_wireframes(ax, camera, gt[sel], [gcol[i] for i in sel], lw=0.9 if matched else 1.3,
                         ls="--" if matched else "-")
    boxes = np.asarray(det_boxes, dtype=np.float64)
    boxes = boxes.reshape(len(det_scores), -1) if len(det_scores) else np.zeros((0, 7))
    keep = np.flatnonzero(np.asarray(status["keep"], dtype=bool))
    dcol = detection_colors(status, has_gt)
    _draw_wireframes(ax, camera, boxes[keep], [dcol[i] for i in keep], lw=1.3)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    meta = sample.get("meta", {})
    ax.set_title(title or f"{meta.get('dataset', '')} frame {meta.get('frame_id', '')}, camera "
                 f"({'image' if camera.image_path else 'LiDAR points'})", fontsize=9)
    add_legend(ax, has_gt, rule_text, score_thr, fontsize=6, loc="lower right")
    return finish(ax, own, path)
