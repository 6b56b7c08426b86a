"""nuScenes LiDAR detection dataset (v1.0-trainval / v1.0-mini / v1.0-test layouts).

::

    data_root/v1.0-<version>/{sample,sample_data,ego_pose,calibrated_sensor,...}.json
    data_root/samples/LIDAR_TOP/*.pcd.bin     keyframes (float32 x, y, z, intensity, ring)
    data_root/sweeps/LIDAR_TOP/*.pcd.bin      the 20 Hz sweeps between keyframes

One sample per LIDAR_TOP keyframe. The previous ``load_sweeps`` sweeps (default 9, so 10 in all) are
moved into the keyframe's LiDAR frame through the ego poses of both timestamps and get a per-point
time lag (seconds). Boxes are moved from the global frame into the keyframe LiDAR frame, with the
velocity (global, from the neighbouring annotations) rotated alike: ``gt_boxes [M, 9]``.
"""
from __future__ import annotations

import json
import os
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..registry import DATASETS
from .base import BaseDataset
from .io.bin_reader import read_points_bin
from .io.errors import DataFormatError, SkipBadFrames, require_file
from .nuscenes_geometry import global_boxes_to_lidar, pose_matrix
from .nuscenes_tables import CATEGORY_TO_DETECTION, NuScenesTables
from .transforms.multi_sweep import accumulate_sweeps

NUSCENES_CLASSES = ("car", "truck", "construction_vehicle", "bus", "trailer", "barrier", "motorcycle", "bicycle",
                    "pedestrian", "traffic_cone")


def split_scene_names(split: str) -> List[str]:
    """Scene names of an official split (``train``, ``val``, ``test``, ``mini_train``, ``mini_val``)."""
    from nuscenes.utils.splits import create_splits_scenes

    splits = create_splits_scenes()
    if split not in splits:
        raise KeyError(f"unknown nuScenes split {split!r}; known: {sorted(splits)}")
    return list(splits[split])


@DATASETS.register()
class NuScenesDataset(SkipBadFrames, BaseDataset):
    """nuScenes keyframes as samples (docs/architecture.md) (``points [N, 5]``: x, y, z, intensity, time lag).

    Args:
        data_root: folder holding ``v1.0-*/``, ``samples/`` and ``sweeps/``.
        version: table folder name, e.g. ``v1.0-mini``.
        split: official split name (scene list from nuscenes-devkit), ``'all'``, or use ``scenes``.
        scenes: explicit scene names (overrides ``split``).
        load_sweeps: previous sweeps merged into each keyframe (0 = keyframe only).
        use_dim: columns kept from the 5-float files.
        filter_empty_gt: drop annotations without LiDAR points (as the benchmark does).
        max_sweep_gap: stop following ``prev`` once a sweep is older than this (s).
        ann_file: index JSON from ``tools/create_data.py nuscenes`` (no table loading at all).
    """

    CLASSES = NUSCENES_CLASSES

    def __init__(self, data_root: str, version: str = "v1.0-trainval", split: str = "train",
                 scenes: Optional[Sequence[str]] = None, load_sweeps: int = 9, use_dim: Sequence[int] = (0, 1, 2, 3),
                 classes: Optional[Sequence[str]] = None, filter_empty_gt: bool = True, max_sweep_gap: float = 1.0,
                 remove_close: float = 1.0, ann_file: Optional[str] = None, skip_bad: bool = False,
                 pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        if classes is not None:
            self.CLASSES = tuple(classes)
        self.data_root, self.version = str(data_root), version
        self.load_sweeps, self.use_dim = load_sweeps, list(use_dim)
        self.filter_empty_gt, self.max_sweep_gap, self.remove_close = filter_empty_gt, max_sweep_gap, remove_close
        self.skip_bad = skip_bad
        self.has_labels = not version.endswith("test")
        self.infos: Optional[List[dict]] = None
        if ann_file is not None:
            require_file(ann_file)
            with open(ann_file) as f:
                self.infos = json.load(f)["infos"]
            self.sample_tokens = [i["sample_token"] for i in self.infos]
            return
        self.db = NuScenesTables(self.data_root, version)
        by_name = {s["name"]: tok for tok, s in self.db.tables["scene"].items()}
        if scenes is None:
            scenes = list(by_name) if split == "all" else [n for n in split_scene_names(split) if n in by_name]
        unknown = [n for n in scenes if n not in by_name]
        if unknown:
            raise DataFormatError(os.path.join(self.data_root, version, "scene.json"), f"scenes {unknown} not found")
        self.sample_tokens = [t for n in scenes for t in self.db.scene_samples(by_name[n])]

    def __len__(self) -> int:
        return len(self.sample_tokens)

    def _lidar_pose(self, sd: dict):
        cs = self.db.get("calibrated_sensor", sd["calibrated_sensor_token"])
        pose = self.db.get("ego_pose", sd["ego_pose_token"])
        lidar2ego = pose_matrix(cs["translation"], cs["rotation"])
        ego2global = pose_matrix(pose["translation"], pose["rotation"])
        return lidar2ego, ego2global

    def sweep_infos(self, key_sd: dict, lidar2global: np.ndarray) -> List[dict]:
        """Records (newest first) for :func:`accumulate_sweeps`, following ``prev`` links."""
        global2lidar = np.linalg.inv(lidar2global)
        out, tok = [], key_sd["prev"]
        while tok and len(out) < max(self.load_sweeps, 0):
            sd = self.db.get("sample_data", tok)
            lag = (key_sd["timestamp"] - sd["timestamp"]) * 1e-6
            if lag > self.max_sweep_gap:
                break
            l2e, e2g = self._lidar_pose(sd)
            m = global2lidar @ e2g @ l2e
            out.append(dict(data_path=os.path.join(self.data_root, sd["filename"]), time_lag=float(lag),
                            sensor2lidar_rotation=m[:3, :3].tolist(), sensor2lidar_translation=m[:3, 3].tolist(),
                            timestamp=sd["timestamp"]))
            tok = sd["prev"]
        return out

    def _velocity(self, ann: dict) -> np.ndarray:
        """Global xy velocity (m/s) from the neighbouring annotations of the instance; 0 when unknown."""
        prev = self.db.tables["sample_annotation"].get(ann["prev"]) if ann["prev"] else None
        nxt = self.db.tables["sample_annotation"].get(ann["next"]) if ann["next"] else None
        first, last = prev or ann, nxt or ann
        if first is last:
            return np.zeros(2)
        t0 = self.db.get("sample", first["sample_token"])["timestamp"] * 1e-6
        t1 = self.db.get("sample", last["sample_token"])["timestamp"] * 1e-6
        dt = t1 - t0
        if dt <= 0 or dt > (3.0 if prev and nxt else 1.5):
            return np.zeros(2)
        return (np.asarray(last["translation"][:2]) - np.asarray(first["translation"][:2])) / dt

    def build_info(self, index: int) -> Dict:
        """Everything :meth:`get_sample` needs for one keyframe, as plain JSON-able values (the index
        record that ``tools/create_data.py nuscenes`` writes, so training need not load the tables)."""
        token = self.sample_tokens[index]
        sample_rec = self.db.get("sample", token)
        sd_token = self.db.sample_data_of[token].get("LIDAR_TOP")
        if sd_token is None:
            raise DataFormatError(os.path.join(self.data_root, self.version, "sample_data.json"),
                                  f"sample {token} has no LIDAR_TOP keyframe")
        sd = self.db.get("sample_data", sd_token)
        lidar2ego, ego2global = self._lidar_pose(sd)
        lidar2global = ego2global @ lidar2ego
        info = dict(sample_token=token, scene_token=sample_rec["scene_token"], timestamp=sample_rec["timestamp"],
                    lidar_path=sd["filename"], lidar2ego=lidar2ego.tolist(), ego2global=ego2global.tolist(),
                    sweeps=self.sweep_infos(sd, lidar2global))
        for sw in info["sweeps"]:
            sw["data_path"] = os.path.relpath(sw["data_path"], self.data_root)
        if self.has_labels:
            anns = [self.db.get("sample_annotation", a) for a in self.db.anns_of[token]]
            names = [CATEGORY_TO_DETECTION.get(self.db.category_name(a)) for a in anns]
            keep = [i for i, n in enumerate(names) if n is not None]
            sel = [anns[i] for i in keep]
            boxes = global_boxes_to_lidar(np.array([a["translation"] for a in sel], dtype=np.float64).reshape(-1, 3),
                                          np.array([a["size"] for a in sel], dtype=np.float64).reshape(-1, 3),
                                          np.array([a["rotation"] for a in sel], dtype=np.float64).reshape(-1, 4),
                                          np.array([self._velocity(a) for a in sel], dtype=np.float64).reshape(-1, 2),
                                          np.linalg.inv(lidar2global))
            info.update(gt_boxes=boxes.tolist(), gt_names=[names[i] for i in keep],
                        num_lidar_pts=[int(a["num_lidar_pts"]) for a in sel],
                        num_radar_pts=[int(a.get("num_radar_pts", 0)) for a in sel])
        return info

    def get_sample(self, index: int) -> Dict:
        info = self.infos[index] if self.infos is not None else self.build_info(index)
        lidar_path = os.path.join(self.data_root, info["lidar_path"])
        points = read_points_bin(lidar_path, num_features=5)[:, self.use_dim]
        sweeps = [dict(sw, data_path=os.path.join(self.data_root, sw["data_path"])) for sw in info["sweeps"]]
        if self.load_sweeps > 0:
            points = accumulate_sweeps(points, sweeps, self.load_sweeps, 5, self.use_dim, self.remove_close)
        else:
            points = np.concatenate([points, np.zeros((len(points), 1), np.float32)], axis=1)
        lidar2ego, ego2global = np.asarray(info["lidar2ego"]), np.asarray(info["ego2global"])
        token = info["sample_token"]
        meta = dict(dataset="nuscenes", sample_token=token, frame_id=token, lidar_path=lidar_path,
                    timestamp=info["timestamp"], lidar2ego=lidar2ego, ego2global=ego2global,
                    lidar2global=ego2global @ lidar2ego, sweeps=sweeps, scene_token=info["scene_token"])
        sample = dict(points=points.astype(np.float32))
        if "gt_boxes" in info:
            names = info["gt_names"]
            npts = np.asarray(info["num_lidar_pts"], dtype=np.int64) + np.asarray(info["num_radar_pts"], dtype=np.int64)
            keep = [i for i, n in enumerate(names) if n in self.CLASSES and (not self.filter_empty_gt or npts[i] > 0)]
            boxes = np.asarray(info["gt_boxes"], dtype=np.float32).reshape(-1, 9)
            sample["gt_boxes"] = boxes[keep]
            sample["gt_labels"] = np.array([self.CLASSES.index(names[i]) for i in keep], dtype=np.int64)
            meta["gt_num_lidar_pts"] = np.asarray(info["num_lidar_pts"], dtype=np.int64)[keep]
        sample["meta"] = meta
        return sample
