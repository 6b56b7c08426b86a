"""ScanNet v2 datasets: raw scenes and the widely used preprocessed layout.

Raw (``ScanNetRawDataset``): ``data_root/scans/<scene>/...`` as released (see ``scannet_scene``).
Preprocessed (``ScanNetDataset``), as ``tools/create_data.py scannet`` (and mmdet3d) write it::

    data_root/points/<scene>.bin         float32 [N, 6]  x, y, z (unaligned), r, g, b
    data_root/semantic_mask/<scene>.bin  int64 [N]       NYU40 id per point
    data_root/instance_mask/<scene>.bin  int64 [N]       0 = none, k = object k
    data_root/scannet_infos_<split>.json per scene: axis_align_matrix, instance_nyu40
    data_root/meta_data/scannetv2_<split>.txt

Both give axis-aligned ``points [N, 6]`` (colour scaled to 0..1 unless ``normalize_color=False``),
``pts_semantic_mask`` (20 classes, -1 ignored), ``pts_instance_mask`` (-1 = none) and
``gt_boxes [M, 7]`` / ``gt_labels`` for the 18 detection classes.
"""
from __future__ import annotations

import json
import logging
import os
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..registry import DATASETS
from .base import BaseDataset
from .io.bin_reader import read_points_bin
from .io.errors import DataFormatError, SkipBadFrames, require_file
from .scannet_classes import DET_CLASSES, SEG_CLASSES, SEG_NYU40_IDS, map_nyu40
from .scannet_scene import align_points, instance_boxes, read_label_map, read_raw_scene


def read_scene_list(path) -> List[str]:
    """Scene ids of ``meta_data/scannetv2_<split>.txt`` (``scene%04d_%02d`` per line)."""
    require_file(path)
    with open(path) as f:
        ids = [ln.strip() for ln in f if ln.strip()]
    for no, sid in enumerate(ids, start=1):
        if not (sid.startswith("scene") and len(sid) == 12 and sid[5:9].isdigit() and sid[10:].isdigit()):
            raise DataFormatError(path, f"{sid!r} is not a scene id (sceneXXXX_XX)", line=no)
    return ids


def scene_sample(points: np.ndarray, nyu40: np.ndarray, instance: np.ndarray, instance_nyu40: np.ndarray,
                 axis_align: np.ndarray, scene_id: str, normalize_color: bool) -> Dict:
    """The sample (docs/architecture.md) of one scene from its unaligned points and labels."""
    pts = align_points(points, axis_align)
    if normalize_color:
        pts[:, 3:6] /= 255.0
    boxes, labels = instance_boxes(pts[:, :3], instance, instance_nyu40)
    return dict(points=pts.astype(np.float32), pts_semantic_mask=map_nyu40(nyu40, SEG_NYU40_IDS),
                pts_instance_mask=np.where(instance > 0, instance - 1, -1).astype(np.int64), gt_boxes=boxes,
                gt_labels=labels, meta=dict(dataset="scannet", frame_id=scene_id, axis_align_matrix=axis_align))


class _ScanNetBase(SkipBadFrames, BaseDataset):
    CLASSES = DET_CLASSES
    SEG_CLASSES = SEG_CLASSES

    def __init__(self, data_root, split, scenes, missing, normalize_color, skip_bad, pipeline, test_mode, exists):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self.data_root, self.split = str(data_root), split
        self.normalize_color, self.skip_bad = normalize_color, skip_bad
        if scenes is None:
            scenes = read_scene_list(os.path.join(self.data_root, "meta_data", f"scannetv2_{split}.txt"))
        scenes = list(scenes)
        present = [exists(s) for s in scenes]
        if not all(present):
            first = scenes[present.index(False)]
            if missing == "error":
                raise DataFormatError(os.path.join(self.data_root, first), f"scene listed in split {split!r} is missing "
                                      f"({present.count(False)} of {len(scenes)} absent; missing='skip' uses the rest)")
            scenes = [s for s, p in zip(scenes, present) if p]
        self.scene_ids = scenes

    def __len__(self) -> int:
        return len(self.scene_ids)

    @property
    def metainfo(self):
        return dict(super().metainfo, seg_classes=self.SEG_CLASSES)


@DATASETS.register()
class ScanNetRawDataset(_ScanNetBase):
    """Scenes straight from the raw release (``scans/<scene>/``); slow to parse, see create_data."""

    def __init__(self, data_root: str, split: str = "train", scenes: Optional[Sequence[str]] = None,
                 label_map_file: Optional[str] = None, missing: str = "error", normalize_color: bool = True,
                 skip_bad: bool = False, pipeline=None, test_mode: bool = False):
        root = str(data_root)
        super().__init__(root, split, scenes, missing, normalize_color, skip_bad, pipeline, test_mode,
                         lambda s: os.path.isdir(os.path.join(root, "scans", s)))
        self.label_map = read_label_map(label_map_file) if label_map_file else None

    def get_sample(self, index: int) -> Dict:
        sid = self.scene_ids[index]
        raw = read_raw_scene(os.path.join(self.data_root, "scans", sid), sid, self.label_map)
        return scene_sample(raw["points"], raw["nyu40"], raw["instance"], raw["instance_nyu40"], raw["axis_align"],
                            sid, self.normalize_color)


@DATASETS.register()
class ScanNetDataset(_ScanNetBase):
    """Scenes from the preprocessed layout (fast); ``ann_file`` defaults to ``scannet_infos_<split>.json``."""

    def __init__(self, data_root: str, split: str = "train", scenes: Optional[Sequence[str]] = None,
                 ann_file: Optional[str] = None, missing: str = "error", normalize_color: bool = True,
                 skip_bad: bool = False, pipeline=None, test_mode: bool = False):
        root = str(data_root)
        super().__init__(root, split, scenes, missing, normalize_color, skip_bad, pipeline, test_mode,
                         lambda s: os.path.isfile(os.path.join(root, "points", f"{s}.bin")))
        ann_file = ann_file or os.path.join(root, f"scannet_infos_{split}.json")
        self.infos = {}
        if os.path.isfile(ann_file):
            with open(ann_file) as f:
                self.infos = {e["scene_id"]: e for e in json.load(f)["scenes"]}
        else:
            logging.getLogger("lidar3d.datasets").warning(
                "ScanNetDataset: %s not found; scenes are used without axis alignment and object classes are "
                "the majority semantic label (run tools/create_data.py scannet to write it)", ann_file)

    def get_sample(self, index: int) -> Dict:
        sid = self.scene_ids[index]
        path = lambda sub: os.path.join(self.data_root, sub, f"{sid}.bin")  # noqa: E731
        points = read_points_bin(path("points"), num_features=6)
        n = len(points)
        masks = {}
        for sub in ("semantic_mask", "instance_mask"):
            m = read_points_bin(path(sub), num_features=1, dtype=np.int64, check_finite=False).reshape(-1)
            if len(m) != n:
                raise DataFormatError(path(sub), f"{len(m)} labels for {n} points in points/{sid}.bin")
            masks[sub] = m
        info = self.infos.get(sid, {})
        axis_align = np.asarray(info.get("axis_align_matrix", np.eye(4)), dtype=np.float64)
        instance = masks["instance_mask"]
        if "instance_nyu40" in info:
            inst_nyu40 = np.asarray(info["instance_nyu40"], dtype=np.int64)
        else:   # majority semantic label per instance
            k = int(instance.max(initial=0))
            valid = instance > 0
            pair = np.bincount(instance[valid] * 41 + np.clip(masks["semantic_mask"][valid], 0, 40), minlength=(k + 1) * 41)
            inst_nyu40 = pair.reshape(k + 1, 41)[1:].argmax(1)
        if instance.max(initial=0) > len(inst_nyu40):
            raise DataFormatError(path("instance_mask"), f"instance id {int(instance.max())} but only "
                                                         f"{len(inst_nyu40)} objects in the index")
        return scene_sample(points, masks["semantic_mask"], instance, inst_nyu40, axis_align, sid, self.normalize_color)
