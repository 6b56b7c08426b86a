"""Image-plane view of a synthetic camera: LiDAR points projected with the calibration, true person boxes
(green) and the noisy image detector's boxes (red, with scores)."""
from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from .figure import axes_for, finish


def plot_camera_view(sample: Dict[str, Any], path: Optional[str] = None, ax=None, title: Optional[str] = None):
    """Draw ``points`` projected by ``meta['calib']`` (K, T_cam_from_lidar), ``gt_bboxes_2d`` and
    ``meta['image_detections']``. Writes a PNG when ``path`` is given."""
    from matplotlib.patches import Rectangle

    meta = sample["meta"]
    calib = meta["calib"]
    K, T = np.asarray(calib["K"], np.float64), np.asarray(calib["T_cam_from_lidar"], np.float64)
    w, h = calib["image_size"]
    pts = np.asarray(sample["points"], np.float64)[:, :3]
    cam = pts @ T[:3, :3].T + T[:3, 3]
    front = cam[:, 2] > 0.3
    uv = (cam[front] @ K.T)[:, :2] / cam[front, 2:3]
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    ax, own = axes_for(ax, figsize=(10, 10 * h / w + 0.6))
    ax.scatter(uv[inside, 0], uv[inside, 1], c=np.log(cam[front][inside, 2]), cmap="turbo_r", s=1, linewidths=0)
    for b in np.asarray(sample.get("gt_bboxes_2d", np.zeros((0, 4)))):
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], fill=False, ec="tab:green", lw=1.2))
    det = meta.get("image_detections", {})
    for b, s in zip(det.get("boxes", []), det.get("scores", [])):
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], fill=False, ec="tab:red", lw=0.8, ls="--"))
        ax.text(b[0], b[1] - 2, f"{s:.2f}", color="tab:red", fontsize=6)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_title(title or f"{meta.get('dataset', '')} {meta.get('preset', '')} camera, seq {meta.get('seq_id', '')} "
                 f"frame {meta.get('frame_id', '')}: true boxes green, detector red", fontsize=9)
    return finish(ax, own, path)
