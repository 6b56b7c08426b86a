"""KITTI 3D object detection dataset, read from KITTI's own layout.

::

    data_root/ImageSets/{train,val,test}.txt
    data_root/training/{velodyne,label_2,calib,image_2}/<frame>.{bin,txt,txt,png}
    data_root/testing/{velodyne,calib,image_2}/...

Labels are converted to LiDAR boxes at load time (see ``kitti_label``). ``gt_boxes`` keep the
objects of ``classes``; the full label table, with DontCare regions, difficulty fields and 2D boxes,
stays in ``meta['annos']`` for the official-style metric.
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
from .kitti_calib import complete_calib, frustum_mask, png_size, read_kitti_calib
from .kitti_label import camera_boxes_to_lidar, read_kitti_label
from .kitti_label import KITTI_TYPES
import difflib

logger = logging.getLogger("lidar3d.datasets")


def read_split_file(path) -> List[str]:
    """Frame ids from an ``ImageSets/*.txt`` (one id per line; blank lines ignored)."""
    require_file(path)
    with open(path) as f:
        ids = [ln.strip() for ln in f if ln.strip()]
    for no, fid in enumerate(ids, start=1):
        if not fid.isdigit():
            raise DataFormatError(path, f"frame id {fid!r} is not a number", line=no)
    return ids


@DATASETS.register()
class KittiDataset(SkipBadFrames, BaseDataset):
    """KITTI frames as samples (the sample contract of docs/architecture.md).

    Args:
        data_root: folder with ``ImageSets/`` and ``training/`` (``testing/``).
        split: ``train``, ``val``, ``trainval`` or ``test`` (which list in ImageSets, and which folder).
        ann_file: optional index JSON written by ``tools/create_data.py kitti`` (skips text parsing).
        classes: label space of ``gt_labels``.
        frame_ids: explicit frame list (overrides the split file).
        missing: ``'error'`` (default) or ``'skip'`` for frames listed but absent on disk.
        reduce_to_frustum: keep only points projecting into image_2 (the "reduced" cloud).
        load_dim / use_dim: floats per point in the file / kept (x, y, z, reflectance).
        skip_bad: log and skip frames with bad files instead of raising.
    """

    CLASSES = ("Car", "Pedestrian", "Cyclist")

    def __init__(self, data_root: str, split: str = "train", ann_file: Optional[str] = None,
                 classes: Optional[Sequence[str]] = None, frame_ids: Optional[Sequence[str]] = None,
                 missing: str = "error", reduce_to_frustum: bool = False, load_dim: int = 4, use_dim: int = 4,
                 skip_bad: bool = False, pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        if classes is not None:

            unknown = [c for c in classes if c not in KITTI_TYPES or c == "DontCare"]
            if unknown:
                hints = {c: difflib.get_close_matches(c, KITTI_TYPES, n=1) for c in unknown}
                raise ValueError(f"KittiDataset: unknown class(es) {unknown} (closest: {hints}); KITTI object "
                                 f"types are {[t for t in KITTI_TYPES if t != 'DontCare']}")
            self.CLASSES = tuple(classes)
        if missing not in ("error", "skip"):
            raise ValueError(f"KittiDataset: missing must be 'error' or 'skip', got {missing!r}")
        self.data_root = str(data_root)
        self.split = split
        self.folder = os.path.join(self.data_root, "testing" if split == "test" else "training")
        self.has_labels = split != "test"
        self.reduce_to_frustum = reduce_to_frustum
        self.load_dim, self.use_dim = load_dim, use_dim
        self.skip_bad = skip_bad
        self.infos: Optional[List[dict]] = None
        if ann_file is not None:
            require_file(ann_file)
            with open(ann_file) as f:
                index = json.load(f)
            self.infos = index["frames"]
            ids = [info["frame_id"] for info in self.infos]
        elif frame_ids is not None:
            ids = [str(i) for i in frame_ids]
        else:
            names = ["train", "val"] if split == "trainval" else [split]
            ids = [i for n in names for i in read_split_file(os.path.join(self.data_root, "ImageSets", f"{n}.txt"))]
        present = [os.path.isfile(self._path("velodyne", i, ".bin")) for i in ids]
        if not all(present):
            absent = [i for i, p in zip(ids, present) if not p]
            if missing == "error":
                raise DataFormatError(self._path("velodyne", absent[0], ".bin"),
                                      f"listed in split {split!r} but missing ({len(absent)} of {len(ids)} frames "
                                      f"absent; pass missing='skip' to use the frames present)")
            logger.warning("KittiDataset: %d of %d frames of split %r are absent and skipped",
                           len(absent), len(ids), split)
            if self.infos is not None:
                self.infos = [info for info, p in zip(self.infos, present) if p]
            ids = [i for i, p in zip(ids, present) if p]
        self.frame_ids = ids

    def _path(self, sub: str, frame_id: str, ext: str) -> str:
        return os.path.join(self.folder, sub, f"{frame_id}{ext}")

    def __len__(self) -> int:
        return len(self.frame_ids)

    def load_annos(self, index: int):
        """``(calib, annos, image_shape)`` of frame ``index`` (from the index file or the text files)."""
        fid = self.frame_ids[index]
        if self.infos is not None:
            info = self.infos[index]
            calib = complete_calib(info["calib"])
            annos = {k: np.asarray(v) for k, v in info["annos"].items()} if info.get("annos") else None
            if annos is not None:
                annos["name"] = annos["name"].astype("<U16")
            return calib, annos, tuple(info["image_shape"]) if info.get("image_shape") else None
        calib = read_kitti_calib(self._path("calib", fid, ".txt"))
        annos = read_kitti_label(self._path("label_2", fid, ".txt")) if self.has_labels else None
        image = self._path("image_2", fid, ".png")
        shape = png_size(image) if os.path.isfile(image) else None
        return calib, annos, shape

    def get_sample(self, index: int) -> Dict:
        fid = self.frame_ids[index]
        lidar_path = self._path("velodyne", fid, ".bin")
        points = read_points_bin(lidar_path, num_features=self.load_dim)[:, :self.use_dim]
        calib, annos, shape = self.load_annos(index)
        if self.reduce_to_frustum:
            if shape is None:
                raise DataFormatError(self._path("image_2", fid, ".png"), "needed for reduce_to_frustum but missing")
            points = points[frustum_mask(points, calib, shape)]
            if len(points) == 0:
                raise DataFormatError(lidar_path, "no point inside the camera frustum")
        sample = dict(points=np.ascontiguousarray(points, dtype=np.float32))
        meta = dict(dataset="kitti", frame_id=fid, lidar_path=lidar_path, calib=calib, image_shape=shape)
        if annos is not None:
            keep = np.isin(annos["name"], self.CLASSES)
            boxes = camera_boxes_to_lidar(annos["dimensions"][keep], annos["location"][keep],
                                          annos["rotation_y"][keep], calib)
            sample["gt_boxes"] = boxes.astype(np.float32).reshape(-1, 7)
            sample["gt_labels"] = np.array([self.CLASSES.index(n) for n in annos["name"][keep]], dtype=np.int64)
            meta["annos"] = annos
        sample["meta"] = meta
        return sample
