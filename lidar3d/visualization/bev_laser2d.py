"""Bird's-eye-view plot of a 2D laser sample: scan points (older scans fainter), person centres."""
from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from .figure import axes_for, finish


def plot_laser2d_sample(sample: Dict[str, Any], path: Optional[str] = None, ax=None, extent: float = 10.0,
                        detections: Optional[Dict[str, np.ndarray]] = None, title: Optional[str] = None):
    """Draw ``scans [T, P]`` / ``gt_centers [M, 2]`` in the sensor frame (x forward = up in the plot).

    Visible persons are green circles of 0.5 m radius, invisible ones grey dashed; ``detections``
    (``centers [K, 2]``, ``scores [K]``) are red crosses. Writes a PNG when ``path`` is given.
    """
    from matplotlib.patches import Circle

    scans = np.asarray(sample["scans"])
    angles = np.asarray(sample["scan_angles"])
    meta = sample.get("meta", {})
    no_ret = meta.get("no_return_value")
    ax, own = axes_for(ax, figsize=(7, 7))
    t_count = len(scans)
    for t, scan in enumerate(scans):
        valid = np.ones(len(scan), bool) if no_ret is None else ~np.isclose(scan, no_ret)
        x, y = scan[valid] * np.cos(angles[valid]), scan[valid] * np.sin(angles[valid])
        last = t == t_count - 1
        # Plot with x forward pointing up and y left pointing left: (-y, x).
        ax.scatter(-y, x, s=3 if last else 1, c="k" if last else "tab:blue",
                   alpha=1.0 if last else 0.15 + 0.3 * t / max(t_count - 1, 1), linewidths=0)
    centers = np.asarray(sample.get("gt_centers", np.zeros((0, 2))))
    visible = np.asarray(meta.get("visible", np.ones(len(centers), bool)))
    for c, v in zip(centers, visible):
        ax.add_patch(Circle((-c[1], c[0]), 0.5, fill=False, ec="tab:green" if v else "0.6",
                            ls="-" if v else "--", lw=1.2))
    if detections is not None and len(detections.get("centers", [])):
        d = np.asarray(detections["centers"])
        ax.scatter(-d[:, 1], d[:, 0], marker="x", c="tab:red", s=30)
    ax.plot([0], [0], marker="^", c="tab:orange", ms=9)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent * 0.3 if angles.max() - angles.min() < 1.5 * np.pi else -extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("-y (m, right)")
    ax.set_ylabel("x (m, forward)")
    ax.set_title(title or f"{meta.get('dataset', '')} {meta.get('preset', '')} seq {meta.get('seq_id', '')} "
                 f"frame {meta.get('frame_id', '')} ({meta.get('layout', '')})", fontsize=9)
    return finish(ax, own, path)
