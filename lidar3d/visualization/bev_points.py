"""Bird's-eye-view and side-view plots of point-cloud samples with their 7-DoF boxes (matplotlib, headless)."""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence

import numpy as np

from .figure import axes_for, finish


def box_corners_bev(boxes: np.ndarray) -> np.ndarray:
    """BEV corners [M, 4, 2] of boxes [M, 7] (x, y, z, dx, dy, dz, yaw), counter-clockwise."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    local = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])[None] * boxes[:, None, 3:5]
    c, s = np.cos(boxes[:, 6])[:, None], np.sin(boxes[:, 6])[:, None]
    return np.stack([c * local[..., 0] - s * local[..., 1] + boxes[:, None, 0],
                     s * local[..., 0] + c * local[..., 1] + boxes[:, None, 1]], -1)


def plot_points_bev(sample: Dict[str, Any], path: Optional[str] = None, ax=None, color_by: str = "auto",
                    class_names: Optional[Sequence[str]] = None, extent: Optional[float] = None,
                    max_points: int = 60000, title: Optional[str] = None, point_size: float = 0.5):
    """Top view of ``points [N, 3+C]`` with ``gt_boxes`` (labelled by ``gt_labels``).

    ``color_by``: 'rgb' (features 3:6 in [0, 1] or [0, 255]), 'semantic' (``pts_semantic_mask``),
    'height' (z), or 'auto' (rgb when there are 3+ features, else height). Writes a PNG if ``path``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    pts = np.asarray(sample["points"], dtype=np.float64)
    if len(pts) > max_points:  # a fixed stride keeps the picture deterministic
        pts_idx = np.linspace(0, len(pts) - 1, max_points).astype(np.int64)
    else:
        pts_idx = np.arange(len(pts))
    p = pts[pts_idx]
    if color_by == "auto":
        color_by = "rgb" if pts.shape[1] >= 6 else "height"
    cmap = None
    if color_by == "rgb":
        col = p[:, 3:6] / (255.0 if p[:, 3:6].max() > 1.5 else 1.0)
        col = np.clip(col, 0, 1)
    elif color_by == "semantic":
        sem = np.asarray(sample["pts_semantic_mask"])[pts_idx]
        col = plt.get_cmap("tab20")(np.where(sem >= 0, sem % 20, 0) / 19.0)
        col[sem < 0] = (0.2, 0.2, 0.2, 1.0)
    else:
        col, cmap = p[:, 2], "viridis"
    ax, own = axes_for(ax, figsize=(8, 8))
    order = np.argsort(p[:, 2], kind="stable")  # draw high points last, like looking down
    ax.scatter(p[order, 0], p[order, 1], c=col[order] if cmap is None else col[order], cmap=cmap,
               s=point_size, linewidths=0)
    boxes = np.asarray(sample.get("gt_boxes", np.zeros((0, 7)))).reshape(-1, 7)
    labels = np.asarray(sample.get("gt_labels", np.zeros(len(boxes), np.int64)))
    for corners, lab in zip(box_corners_bev(boxes), labels):
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec="tab:red", lw=0.9))
        front = corners[[0, 3]].mean(0)  # +x face: shows the heading
        ax.plot([corners.mean(0)[0], front[0]], [corners.mean(0)[1], front[1]], c="tab:red", lw=0.7)
        if class_names is not None and 0 <= lab < len(class_names):
            ax.text(corners[:, 0].max(), corners[:, 1].max(), class_names[lab], fontsize=5, color="tab:red")
    if extent is not None:
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    meta = sample.get("meta", {})
    ax.set_title(title or f"{meta.get('dataset', '')} {meta.get('room_type', meta.get('preset', ''))} "
                 f"frame {meta.get('frame_id', '')}", fontsize=9)
    return finish(ax, own, path)


def plot_points_side(sample: Dict[str, Any], path: Optional[str] = None, ax=None, axis: int = 0,
                     max_points: int = 60000, title: Optional[str] = None):
    """Side view (``axis`` 0: x-z, 1: y-z) coloured like :func:`plot_points_bev` with 'auto'."""

    pts = np.asarray(sample["points"], dtype=np.float64)
    p = pts[np.linspace(0, len(pts) - 1, min(max_points, len(pts))).astype(np.int64)] if len(pts) else pts
    ax, own = axes_for(ax, figsize=(10, 4))
    if p.shape[1] >= 6:
        col = np.clip(p[:, 3:6] / (255.0 if p[:, 3:6].max() > 1.5 else 1.0), 0, 1)
        ax.scatter(p[:, axis], p[:, 2], c=col, s=0.5, linewidths=0)
    else:
        ax.scatter(p[:, axis], p[:, 2], c=p[:, 2], s=0.5, linewidths=0)
    ax.set_aspect("equal")
    ax.set_xlabel("xy"[axis] + " (m)")
    ax.set_ylabel("z (m)")
    if title:
        ax.set_title(title, fontsize=9)
    return finish(ax, own, path)
