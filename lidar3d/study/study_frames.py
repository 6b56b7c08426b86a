"""Run a 2D-laser detector and a 3D-LiDAR detector on the same frames and keep what the study needs.

Each frame record holds the GT person boxes ``[G, 7]`` (box frame: JRDB base / Sim3DLidar ego), their
3D-point and 2D-laser-point counts (the default and 2D-visible settings), and per detector the
detections: ``centers [K, 2]`` and ``boxes [K, 7]`` in the box frame, ``scores [K]``, plus the predict
time. Laser centres are moved from the laser frame into the box frame and lifted to 3D boxes
(:mod:`.lift_boxes`).
"""
from __future__ import annotations

import time
from typing import Any, Dict, List, Optional

import numpy as np
import torch

from ..datasets.collate import collate, move_to
from ..selfsup.label_writer import laser_to_output_frame
from .lift_boxes import lift_bev


def _np(x) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def laser_points_in_box_frame(sample: Dict[str, Any]) -> np.ndarray:
    """The last scan's points ``[P, 2]`` in the frame of the 3D boxes."""
    ranges = _np(sample["scans"]).reshape(-1, len(sample["scan_angles"]))[-1].astype(np.float64)
    ang = _np(sample["scan_angles"]).astype(np.float64)
    xy = np.stack([ranges * np.cos(ang), ranges * np.sin(ang)], 1)
    return laser_to_output_frame(xy, sample.get("meta", {}))


def visibility_counts(sample: Dict[str, Any], person: np.ndarray, radius: float = 0.5):
    """(3D points per GT box, 2D-laser points within ``radius`` of its centre), both ``[G]``."""
    meta = sample.get("meta", {})
    gt = _np(sample["gt_boxes"]).reshape(-1, 7)[person]
    if "gt_num_points" in meta:
        n3d = _np(meta["gt_num_points"])[person]
    elif "num_lidar_points" in meta:
        n3d = _np(meta["num_lidar_points"])[person]
    else:
        raise KeyError("study: the sample meta gives no 3D point count per box (gt_num_points / num_lidar_points)")
    if "gt_num_laser_points" in meta:
        n2d = _np(meta["gt_num_laser_points"])[person]
    else:
        xy = laser_points_in_box_frame(sample)
        n2d = (np.linalg.norm(gt[:, None, :2] - xy[None], axis=2) < radius).sum(1) if len(gt) else np.zeros(0)
    return n3d.astype(np.int64), n2d.astype(np.int64)


def _timed(fn, batch, device) -> tuple:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    t0 = time.perf_counter()
    out = fn(batch)
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    return out[0], time.perf_counter() - t0


def collect_frames(dataset, laser_model, lidar_model, box_height: Dict[str, float], person_label: int = 0,
                   indices=None, device: Optional[str] = None, max_range: Optional[float] = None
                   ) -> List[Dict[str, Any]]:
    """Frame records (module docstring) for ``indices`` of ``dataset`` (all by default). With
    ``max_range`` (m) both detectors' detections beyond it are dropped (match the GT's labelled range)."""
    dev = torch.device(device) if device else next(lidar_model.parameters()).device
    laser_model.eval().to(dev)
    lidar_model.eval().to(dev)
    frames = []
    for i in (range(len(dataset)) if indices is None else indices):
        sample = dataset[i]
        batch = move_to(collate([sample]), dev)
        with torch.no_grad():
            lp, t_laser = _timed(laser_model.predict, batch, dev)
            cp, t_lidar = _timed(lidar_model.predict, batch, dev)
        person = _np(sample["gt_labels"]).reshape(-1) == person_label
        gt = _np(sample["gt_boxes"]).reshape(-1, 7)[person].astype(np.float64)
        n3d, n2d = visibility_counts(sample, person)
        meta = sample.get("meta", {})
        lc = laser_to_output_frame(_np(lp["centers"]).reshape(-1, 2).astype(np.float64), meta)
        bev = _np(lp["boxes"]).reshape(-1, 5).copy() if "boxes" in lp else None
        if bev is not None:
            bev[:, :2] = lc
        laser = dict(centers=lc, scores=_np(lp["scores"]).reshape(-1).astype(np.float64),
                     boxes=lift_bev(lc, box_height["cz"], box_height["dz"], bev))
        boxes = _np(cp.get("boxes_3d", np.zeros((0, 7)))).reshape(-1, _np(cp.get("boxes_3d", np.zeros((0, 7)))).shape[-1] or 7)
        labels = _np(cp.get("labels_3d", np.zeros(len(boxes), np.int64))).reshape(-1)
        keep = labels == person_label
        lidar = dict(boxes=boxes[keep, :7].astype(np.float64), centers=boxes[keep, :2].astype(np.float64),
                     scores=_np(cp["scores_3d"]).reshape(-1)[keep].astype(np.float64))
        if max_range is not None:
            for det in (laser, lidar):
                near = np.hypot(det["centers"][:, 0], det["centers"][:, 1]) <= max_range
                for k in det:
                    det[k] = det[k][near]
        frames.append(dict(gt=gt, n3d=n3d, n2d=n2d, laser=laser, lidar=lidar, time_laser=t_laser,
                           time_lidar=t_lidar, frame_id=str(meta.get("frame_id", i))))
    return frames
