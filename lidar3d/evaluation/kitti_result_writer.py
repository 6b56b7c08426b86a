"""KITTI result writer: LiDAR-frame predictions -> ``label_2``-style text files with scores.

Each predicted box is converted back to the rectified camera frame (inverse of the loader's
conversion), its 2D box is the projection of its 8 corners into image_2 clipped to the image, and
``alpha`` is recomputed from the location. Boxes whose centre lies behind the camera cannot have a
2D box and are dropped (the KITTI server rejects them too).
"""
from __future__ import annotations

import os
from typing import Dict, Optional, Sequence

import numpy as np

from ..datasets.kitti_calib import project_camera_to_image
from ..datasets.kitti_label import (camera_box_corners, empty_annos, format_kitti_line, lidar_boxes_to_camera,
                                    observation_angle)


def predictions_to_kitti_annos(boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray, classes: Sequence[str],
                               calib: Dict[str, np.ndarray], image_shape: Optional[Sequence[int]] = None) -> Dict:
    """LiDAR boxes ``[K, 7]`` + scores/labels ``[K]`` -> KITTI annotation arrays (as ``read_kitti_label``)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, np.shape(boxes)[-1] if np.ndim(boxes) == 2 else 7)[:, :7]
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    if len(boxes) == 0:
        return empty_annos()
    dims, loc, ry = lidar_boxes_to_camera(boxes, calib)
    corners = camera_box_corners(dims, loc, ry)                       # [K, 8, 3]
    uv = project_camera_to_image(corners.reshape(-1, 3), calib).reshape(-1, 8, 2)
    bbox = np.concatenate([uv.min(1), uv.max(1)], axis=1)
    if image_shape is not None:
        h, w = image_shape
        bbox = np.clip(bbox, 0, [w - 1, h - 1, w - 1, h - 1])
    keep = loc[:, 2] > 0
    names = np.asarray([classes[i] for i in labels], dtype="<U16")
    return dict(name=names[keep], truncated=np.zeros(keep.sum()), occluded=np.zeros(keep.sum(), dtype=np.int64),
                alpha=observation_angle(loc, ry)[keep], bbox=bbox[keep], dimensions=dims[keep], location=loc[keep],
                rotation_y=ry[keep], score=scores[keep], boxes_lidar=boxes[keep])


def format_kitti_annos(annos: Dict) -> str:
    """The text of one result file (one line per object, score last)."""
    lines = [format_kitti_line(annos["name"][i], annos["truncated"][i], annos["occluded"][i], annos["alpha"][i],
                               annos["bbox"][i], annos["dimensions"][i], annos["location"][i],
                               annos["rotation_y"][i], annos["score"][i]) for i in range(len(annos["name"]))]
    return "\n".join(lines) + ("\n" if lines else "")


def write_kitti_results(out_dir: str, frame_id: str, annos: Dict) -> str:
    """Write ``out_dir/<frame_id>.txt`` (an empty file when nothing was detected); returns the path."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"{frame_id}.txt")
    with open(path, "w") as f:
        f.write(format_kitti_annos(annos))
    return path
