"""The camera of a sample, for drawing LiDAR-frame points and boxes on its image.

Three kinds: KITTI image_2 (``meta['calib']`` with P2 / R0_rect / Tr_velo_to_cam; the PNG next to the
velodyne folder), the synthetic worlds' pinhole camera (``meta['calib']`` with K / T_cam_from_lidar;
no image file), and the JRDB stitched panorama (the DR-SPAAM cylindrical model of
:func:`lidar3d.datasets.jrdb_calib.project_to_stitched`; ``images/image_stitched/<seq>/<frame>.jpg``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np
from ..datasets.jrdb_calib import STITCHED_HEIGHT, STITCHED_WIDTH
from ..datasets.synthetic.pinhole_camera import project
from ..datasets.jrdb_calib import project_to_stitched
from ..datasets.kitti_calib import lidar_to_camera, project_camera_to_image
from ..datasets.kitti_calib import lidar_to_camera


@dataclass
class SampleCamera:
    """``kind`` ('kitti', 'pinhole', 'jrdb_stitched'), ``size`` (W, H) pixels, ``image_path`` (or None),
    ``calib`` (the sample's calibration dict; unused for JRDB)."""

    kind: str
    size: Tuple[int, int]
    image_path: Optional[str]
    calib: Optional[Dict[str, Any]] = None

    def project(self, xyz: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """LiDAR-frame points ``[N, 3]`` -> pixels ``uv [N, 2]`` and ``in_front [N]`` (depth > 0.1 m;
        for the panorama: not at the sensor axis)."""
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if self.kind == "jrdb_stitched":

            u, v, _ = project_to_stitched(xyz)
            return np.stack([u, v], axis=1), np.hypot(xyz[:, 0], xyz[:, 1]) > 0.1
        if self.kind == "kitti":

            cam = lidar_to_camera(xyz, self.calib)
            return project_camera_to_image(cam, self.calib), cam[:, 2] > 0.1

        uv, depth = project(xyz, np.asarray(self.calib["K"], np.float64),
                            np.asarray(self.calib["T_cam_from_lidar"], np.float64))
        return np.nan_to_num(uv), depth > 0.1

    def depth(self, xyz: np.ndarray) -> np.ndarray:
        """Distance used to colour points (m): camera depth, or horizontal range for the panorama."""
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if self.kind == "kitti":

            return lidar_to_camera(xyz, self.calib)[:, 2]
        if self.kind == "pinhole":
            t = np.asarray(self.calib["T_cam_from_lidar"], np.float64)
            return xyz @ t[2, :3] + t[2, 3]
        return np.hypot(xyz[:, 0], xyz[:, 1])


def sample_camera(sample: Dict[str, Any], dataset: Any = None) -> Optional[SampleCamera]:
    """The camera of ``sample`` (None when it has none). ``dataset`` locates the JRDB images (its ``root``)."""
    meta = sample.get("meta", {})
    calib = meta.get("calib")
    if meta.get("dataset") == "kitti" and calib is not None:
        lidar = meta.get("lidar_path", "")
        image = os.path.join(os.path.dirname(os.path.dirname(lidar)), "image_2",
                             os.path.splitext(os.path.basename(lidar))[0] + ".png") if lidar else None
        shape = meta.get("image_shape") or (375, 1242)
        return SampleCamera("kitti", (int(shape[1]), int(shape[0])), image if image and os.path.isfile(image) else None,
                            calib)
    if isinstance(calib, dict) and "K" in calib and "T_cam_from_lidar" in calib:
        w, h = calib["image_size"]
        return SampleCamera("pinhole", (int(w), int(h)), None, calib)
    if meta.get("dataset") == "jrdb":

        image = None
        root = getattr(dataset, "root", None)
        if root is not None:
            path = os.path.join(root, "images", "image_stitched", str(meta["sequence"]),
                                f"{int(meta.get('image_frame', meta['frame'])):06d}.jpg")
            image = path if os.path.isfile(path) else None
        return SampleCamera("jrdb_stitched", (STITCHED_WIDTH, STITCHED_HEIGHT), image)
    return None
