"""Camera models that map 2D-laser points into the image the person boxes live in.

Pseudo-labelling (thesis 5.3) only needs ``project(xyz [N, 3] laser frame) -> (uv [N, 2] px, depth [N] m)``,
the image size, and the vertical focal length (pixels per metre of height at 1 m depth) for the
person-height check. Two models cover the data here:

* :class:`PinholeCamera`: intrinsics ``K`` and extrinsics ``T_cam_from_laser`` (Sim3DLidar, any
  rectified camera);
* :class:`StitchedCamera`: JRDB's cylindrical stitched panorama (3760 x 480), laser -> base frame with
  the JRDB laser yaw, then the DR-SPAAM cylindrical projection.
"""
from __future__ import annotations

from typing import Any, Dict, Tuple

import numpy as np
import torch
from ..datasets.jrdb_calib import LASER_YAW, STITCHED_HEIGHT, STITCHED_WIDTH


def project_points(xyz: torch.Tensor, K: torch.Tensor, T_cam_from_laser: torch.Tensor
                   ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Pinhole projection. xyz [N, 3] m (laser frame), K [3, 3], T [4, 4] -> uv [N, 2] px, depth [N] m.

    The camera frame is x right, y down, z forward (depth); points with depth <= 0 get uv = nan.
    """
    K = torch.as_tensor(K, dtype=xyz.dtype, device=xyz.device)
    T = torch.as_tensor(T_cam_from_laser, dtype=xyz.dtype, device=xyz.device)
    cam = xyz @ T[:3, :3].T + T[:3, 3]
    depth = cam[:, 2]
    pix = cam @ K.T
    uv = pix[:, :2] / depth.clamp(min=1e-9)[:, None]
    uv = torch.where((depth > 0)[:, None], uv, torch.full_like(uv, float("nan")))
    return uv, depth


class PinholeCamera:
    """Pinhole camera: ``K [3, 3]``, ``T_cam_from_laser [4, 4]`` (camera x right, y down, z forward)."""

    def __init__(self, K, T_cam_from_laser, image_size: Tuple[int, int]):
        self.K = torch.as_tensor(np.asarray(K), dtype=torch.float32)
        self.T = torch.as_tensor(np.asarray(T_cam_from_laser), dtype=torch.float32)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.focal_v = float(self.K[1, 1])

    def project(self, xyz: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        return project_points(xyz, self.K.to(xyz.device), self.T.to(xyz.device))


class StitchedCamera:
    """JRDB stitched panorama. ``laser_z`` (m) is the laser plane's height in the base frame."""

    def __init__(self, laser_z: float = -0.5, laser_yaw: float = None):
        self.laser_z = float(laser_z)
        self.laser_yaw = LASER_YAW if laser_yaw is None else float(laser_yaw)
        self.image_size = (STITCHED_WIDTH, STITCHED_HEIGHT)
        self.focal_v = 485.78          # the cylindrical model's vertical scale (see project_to_stitched)

    def project(self, xyz: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """The laser points' ``z`` column is ignored: the scan plane sits at ``laser_z`` in the base frame."""
        W, H = self.image_size
        c, s = np.cos(self.laser_yaw), np.sin(self.laser_yaw)
        x = c * xyz[:, 0] - s * xyz[:, 1]
        y = s * xyz[:, 0] + c * xyz[:, 1]
        theta = torch.atan2(-y, x)
        depth = torch.hypot(x, y)
        u = W * (theta / (2 * np.pi) + 0.5)
        v = self.focal_v * (-self.laser_z / depth.clamp(min=1e-6)) + 0.4375 * H
        uv = torch.stack([u, v], dim=1)
        return torch.where((depth > 1e-6)[:, None], uv, torch.full_like(uv, float("nan"))), depth


def camera_from_meta(meta: Dict[str, Any], jrdb_laser_z: float = -0.5):
    """The camera of a sample: Sim3DLidar's ``meta['calib']`` (pinhole) or JRDB's stitched panorama."""
    calib = meta.get("calib")
    if isinstance(calib, dict) and "K" in calib and "T_cam_from_laser" in calib:
        return PinholeCamera(calib["K"], calib["T_cam_from_laser"], calib["image_size"])
    if str(meta.get("dataset", "")).lower() == "jrdb":
        return StitchedCamera(laser_z=jrdb_laser_z)
    raise KeyError(f"no camera calibration in sample meta (keys {sorted(meta)}): need meta['calib'] with K, "
                   f"T_cam_from_laser and image_size, or a JRDB sample")
