"""JRDB (JackRabbot) dataset: merged 3D clouds, 3D person boxes, the merged 2D laser, camera boxes.

Layout under ``data_root/<subset>/`` (``train_dataset`` by default)::

    pointclouds/{upper,lower}_velodyne/<seq>/<frame>.pcd    binary_compressed PCD per lidar
    labels/labels_3d/<seq>.json                            3D boxes (train only)
    labels/labels_2d_stitched/<seq>.json                   2D boxes on the stitched image
    detections/detections_2d_stitched/<seq>.json           shipped Faster R-CNN person detections
    timestamps/<seq>/frames_pc.json, frames_img.json       frame times
    lasers/<seq>/<idx>.txt, lasers/<seq>/timestamps.txt    merged 360 deg 2D laser (DR-SPAAM extraction)
    timestamps/<seq>/frames_pc_im_laser.json               optional precomputed association

The point cloud is the master clock: each labelled cloud frame takes the laser scan and camera frame
nearest in time. ``points [N, 4]`` (x, y, z, intensity) are both lidars in the base frame.
2D laser: ``scans [T, 1091]`` (oldest first, earlier indices clamped at 0), ``scan_angles`` =
linspace(-pi, pi, 1091) in the laser frame (x forward, y left), ``gt_centers [M, 2]`` in that frame.
Per box ``meta['gt_num_points']`` (3D points, from the labels) and ``meta['gt_num_laser_points']``
(laser points within 0.5 m of the box centre) feed the default and 2D-visible evaluation settings.
"""
from __future__ import annotations

import glob
import os
from typing import Dict, List, Optional, Sequence, Union

import numpy as np

from ..registry import DATASETS
from .base import BaseDataset
from .io.errors import DataFormatError, SkipBadFrames, require_file
from .io.pcd_reader import pcd_points, read_pcd
from .jrdb_calib import LASER_BEAMS, laser_angles, laser_to_base_xy, load_calibration, transform_points
from .jrdb_labels import (nearest, parse_boxes_2d, parse_boxes_3d, read_frame_times, read_json, read_laser_times)
from .jrdb_splits import SPLITS
from ..utils import strict_json

NO_RETURN = 29.99   # range given to non-finite laser readings (the DR-SPAAM cut-out padding value)


def read_laser_scan(path, num_beams: int = LASER_BEAMS) -> np.ndarray:
    """One ``lasers/<seq>/<idx>.txt`` scan ``[num_beams]`` (metres); NaN is an error, inf -> 29.99."""
    require_file(path)
    try:
        ranges = np.loadtxt(path, dtype=np.float32, ndmin=1)
    except ValueError as err:
        raise DataFormatError(path, f"ranges are not numbers ({err})", line=1) from None
    if ranges.size != num_beams:
        raise DataFormatError(path, f"{ranges.size} ranges, expected {num_beams}", line=1)
    if np.isnan(ranges).any():
        raise DataFormatError(path, f"NaN range at beam {int(np.flatnonzero(np.isnan(ranges))[0])}", line=1)
    return np.where(np.isfinite(ranges), ranges, NO_RETURN).astype(np.float32)


@DATASETS.register()
class JRDBDataset(SkipBadFrames, BaseDataset):
    """JRDB frames as samples (docs/architecture.md) (3D detection and/or 2D laser detection).

    Args:
        data_root: folder holding ``train_dataset/`` (``test_dataset/``).
        split: ``'thesis_train'`` / ``'thesis_test'`` (table 5.1), ``'all'`` (every sequence present),
            or use ``sequences``.
        subset: ``train_dataset`` or ``test_dataset`` (or the newer release names).
        labels: ``True`` (need labels_3d; only labelled frames), ``False`` (every cloud, no boxes),
            ``'auto'`` (labels where the JSON exists).
        load_laser: ``True``, ``False`` or ``'auto'`` (when ``lasers/<seq>`` exists).
        num_scans / scan_stride: temporal 2D-laser input (DR-SPAAM on JRDB: 10 and 1).
        calibration: ``'dr_spaam'`` constants or ``'lidars_yaml'``.
        load_points: read the two 3D clouds (False for 2D-laser-only training: much faster).
        missing: ``'error'`` or ``'skip'`` for split sequences that are not on disk.
    """

    CLASSES = ("pedestrian",)

    def __init__(self, data_root: str, split: str = "thesis_train", sequences: Optional[Sequence[str]] = None,
                 subset: str = "train_dataset", labels: Union[bool, str] = "auto", load_laser: Union[bool, str] = "auto",
                 num_scans: int = 1, scan_stride: int = 1, calibration: str = "dr_spaam",
                 laser_visible_radius: float = 0.5, load_points: bool = True, missing: str = "error",
                 skip_bad: bool = False, pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self.root = os.path.join(str(data_root), subset)
        self.labels_mode, self.laser_mode = labels, load_laser
        self.num_scans, self.scan_stride = num_scans, scan_stride
        self.visible_radius, self.skip_bad, self.load_clouds = laser_visible_radius, skip_bad, load_points
        self.calib = load_calibration(calibration, self.root)
        if sequences is None:
            if split == "all":
                sequences = sorted(os.listdir(os.path.join(self.root, "pointclouds", "upper_velodyne")))
            elif split in SPLITS:
                sequences = SPLITS[split]
            else:
                raise KeyError(f"JRDBDataset: unknown split {split!r}; known: all, {', '.join(SPLITS)}")
        present = [os.path.isdir(self._seq_dir("pointclouds/upper_velodyne", s)) for s in sequences]
        if not all(present):
            absent = [s for s, p in zip(sequences, present) if not p]
            if missing == "error":
                raise DataFormatError(self._seq_dir("pointclouds/upper_velodyne", absent[0]),
                                      f"sequence of split {split!r} not found ({len(absent)} of {len(sequences)} "
                                      f"absent; missing='skip' uses the rest)")
            sequences = [s for s, p in zip(sequences, present) if p]
        self.sequences = list(sequences)
        self.frames: List[tuple] = []
        self._seq = {}
        for seq in self.sequences:
            self._seq[seq] = info = self._index_sequence(seq)
            self.frames += [(seq, f) for f in info["frames"]]

    def _seq_dir(self, sub: str, seq: str) -> str:
        return os.path.join(self.root, sub, seq)

    def _index_sequence(self, seq: str) -> Dict:
        label_path = os.path.join(self.root, "labels", "labels_3d", f"{seq}.json")
        info: Dict = dict(labels=None, labels_2d=None, detections_2d=None, laser_of=None, image_of=None)
        if self.labels_mode is True or (self.labels_mode == "auto" and os.path.isfile(label_path)):
            doc = read_json(label_path)
            if not isinstance(doc, dict) or "labels" not in doc:
                raise DataFormatError(label_path, "no top-level 'labels'")
            if not isinstance(doc["labels"], dict):
                raise DataFormatError(label_path, f"'labels' must map frame file names ('000000.pcd') to box "
                                                  f"lists, got a {type(doc['labels']).__name__}")
            info["labels"], info["labels_path"] = doc["labels"], label_path
            frames = []
            for k in doc["labels"]:
                stem = os.path.splitext(str(k))[0]
                if not stem.isdigit():
                    raise DataFormatError(label_path, f"'labels' key {k!r} is not a frame file name like '000000.pcd'")
                frames.append(int(stem))
            frames.sort()
        else:
            files = glob.glob(os.path.join(self._seq_dir("pointclouds/upper_velodyne", seq), "*.pcd"))
            frames = sorted(int(os.path.splitext(os.path.basename(f))[0]) for f in files)
        info["frames"] = frames
        for key, sub, top in (("labels_2d", "labels/labels_2d_stitched", "labels"),
                              ("detections_2d", "detections/detections_2d_stitched", "detections")):
            path = os.path.join(self.root, sub, f"{seq}.json")
            if os.path.isfile(path):
                info[key], info[key + "_path"] = read_json(path).get(top, {}), path
        ts_dir = os.path.join(self.root, "timestamps", seq)
        pc_times = read_frame_times(os.path.join(ts_dir, "frames_pc.json")) \
            if os.path.isfile(os.path.join(ts_dir, "frames_pc.json")) else None
        info["pc_times"] = pc_times
        if os.path.isfile(os.path.join(ts_dir, "frames_img.json")) and pc_times is not None:
            img = read_frame_times(os.path.join(ts_dir, "frames_img.json"))
            ids, times = np.array(sorted(img)), np.array([img[i] for i in sorted(img)])
            info["image_of"] = {f: int(ids[nearest(times, pc_times[f])]) for f in frames if f in pc_times}
        laser_dir = self._seq_dir("lasers", seq)
        want = self.laser_mode is True or (self.laser_mode == "auto" and os.path.isdir(laser_dir))
        if want:
            assoc = os.path.join(ts_dir, "frames_pc_im_laser.json")
            if os.path.isfile(assoc):
                doc = read_json(assoc)
                info["laser_of"] = {int(d["frame_id"]): int(os.path.splitext(os.path.basename(d["laser_frame"]["url"]))[0])
                                    for d in doc["data"]}
            else:
                if pc_times is None:
                    raise DataFormatError(os.path.join(ts_dir, "frames_pc.json"),
                                          "needed to associate laser scans with clouds")
                lt = read_laser_times(os.path.join(laser_dir, "timestamps.txt"))
                info["laser_of"] = {f: nearest(lt, pc_times[f]) for f in frames if f in pc_times}
            info["num_laser"] = len(glob.glob(os.path.join(laser_dir, "*.txt"))) - 1
        return info

    def __len__(self) -> int:
        return len(self.frames)

    def load_points(self, seq: str, frame: int) -> np.ndarray:
        """Both clouds merged in the base frame: ``[N, 4]`` x, y, z, intensity (upper first)."""
        clouds = []
        for sensor, key in (("upper_velodyne", "upper2base"), ("lower_velodyne", "lower2base")):
            path = os.path.join(self._seq_dir(f"pointclouds/{sensor}", seq), f"{frame:06d}.pcd")
            pts = pcd_points(read_pcd(path), ("x", "y", "z", "intensity"), path)
            if not np.isfinite(pts[:, :3]).all():
                raise DataFormatError(path, "NaN/inf point coordinates")
            clouds.append(transform_points(pts, self.calib[key]))
        points = np.concatenate(clouds)
        if len(points) == 0:
            raise DataFormatError(self._seq_dir("pointclouds/upper_velodyne", seq), f"frame {frame:06d}: empty scan")
        return points

    def get_sample(self, index: int) -> Dict:
        seq, frame = self.frames[index]
        info = self._seq[seq]
        sample = dict(points=self.load_points(seq, frame)) if self.load_clouds else {}
        meta = dict(dataset="jrdb", sequence=seq, frame=frame, frame_id=f"{seq}/{frame:06d}")
        if info["labels"] is not None:
            objs = info["labels"].get(f"{frame:06d}.pcd", [])
            b = parse_boxes_3d(objs, info["labels_path"], f"{frame:06d}.pcd")
            sample["gt_boxes"] = b["boxes"].astype(np.float32)
            sample["gt_labels"] = np.zeros(len(b["boxes"]), dtype=np.int64)
            meta.update(gt_num_points=b["num_points"], label_ids=b["label_ids"])
        image_frame = (info["image_of"] or {}).get(frame, frame)
        meta["image_frame"] = image_frame
        if info["labels_2d"] is not None:
            b2 = parse_boxes_2d(info["labels_2d"].get(f"{image_frame:06d}.jpg", []), info["labels_2d_path"],
                                f"{image_frame:06d}.jpg")
            sample["gt_bboxes_2d"] = b2["boxes"]
            meta["label_ids_2d"] = b2["label_ids"]
        if info["detections_2d"] is not None:
            meta["detections_2d"] = parse_boxes_2d(info["detections_2d"].get(f"{image_frame:06d}.jpg", []),
                                                   info["detections_2d_path"], f"{image_frame:06d}.jpg")
        if info["laser_of"] is not None:
            if frame not in info["laser_of"]:
                raise DataFormatError(os.path.join(self.root, "timestamps", seq), f"no laser scan for frame {frame}")
            idx = info["laser_of"][frame]
            picks = np.clip(idx - self.scan_stride * np.arange(self.num_scans)[::-1], 0, None)
            scans = np.stack([read_laser_scan(os.path.join(self._seq_dir("lasers", seq), f"{i:06d}.txt")) for i in picks])
            angles = laser_angles(scans.shape[1])
            sample["scans"], sample["scan_angles"] = scans, angles
            meta["laser_frame"] = idx
            if "gt_boxes" in sample:
                inv = np.linalg.inv(self.calib["laser2base"])
                centres = sample["gt_boxes"][:, :2].astype(np.float64) @ inv[:2, :2].T
                sample["gt_centers"] = centres.astype(np.float32)
                xy = laser_to_base_xy(scans[-1].astype(np.float64), angles.astype(np.float64))
                d = np.linalg.norm(sample["gt_boxes"][:, None, :2] - xy[None], axis=2)    # [M, P]
                meta["gt_num_laser_points"] = (d < self.visible_radius).sum(1).astype(np.int64)
        sample["meta"] = meta
        return sample


def write_frame_association(subset_root: str, seq: str) -> str:
    """Write ``timestamps/<seq>/frames_pc_im_laser.json``: for each cloud frame the nearest camera frame
    and laser scan in time (the DR-SPAAM preprocessing output, read back by :class:`JRDBDataset`)."""

    ts = os.path.join(subset_root, "timestamps", seq)
    pc = read_frame_times(os.path.join(ts, "frames_pc.json"))
    img_path = os.path.join(ts, "frames_img.json")
    img = read_frame_times(img_path) if os.path.isfile(img_path) else {}
    img_ids = np.array(sorted(img))
    img_t = np.array([img[i] for i in img_ids]) if len(img_ids) else np.zeros(0)
    laser_t = read_laser_times(os.path.join(subset_root, "lasers", seq, "timestamps.txt"))
    data = []
    for frame in sorted(pc):
        t = pc[frame]
        k = nearest(laser_t, t)
        entry = dict(frame_id=frame, timestamp=t, pc_frame=frame,
                     laser_frame=dict(url=f"lasers/{seq}/{k:06d}.txt", name="laser_combined", timestamp=float(laser_t[k])))
        if len(img_ids):
            entry["im_frame"] = int(img_ids[nearest(img_t, t)])
        data.append(entry)
    path = os.path.join(ts, "frames_pc_im_laser.json")
    with open(path, "w") as f:
        strict_json.dump(dict(data=data), f)
    return path
