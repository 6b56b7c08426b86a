"""DROW v2 2D laser dataset (``DROWv2-data.zip`` layout; format notes in ``../shared/data/drow/FORMAT.md``).

::

    data_root/{train,val,test}/<recording>.bag.csv     seq, time, 450 ranges per line (SICK S300, 225 deg)
    data_root/{train,val,test}/<recording>.bag.wp      persons:        seq,[[r, phi], ...] per annotated scan
    data_root/{train,val,test}/<recording>.bag.wc/.wa  wheelchairs / walking aids (same lines)
    data_root/{train,val,test}/<recording>.bag.odom2   seq, time, x, y, phi odometry

One sample per annotated scan, with the previous ``num_scans - 1`` scans (``scan_stride`` apart,
clamped at the recording's first scan): ``scans [T, 450]`` oldest first. Beam i has angle
``linspace(-112.25, 112.25, 450)`` degrees (0.5 deg steps). Annotations use the same angles, so the
frame is ``x = r cos(phi)``, ``y = r sin(phi)`` for scans and labels alike (self-consistent; the
dataset's own documentation is ambiguous about which side is left). The split is by recording:
the ``train``/``val``/``test`` folders of the release.
"""
from __future__ import annotations

import glob
import json
import os
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..registry import DATASETS
from .base import BaseDataset
from .io.errors import DataFormatError, SkipBadFrames, require_file

NUM_BEAMS = 450
ANNOTATION_FILES = (("person", ".wp"), ("wheelchair", ".wc"), ("walker", ".wa"))


def drow_angles(num_beams: int = NUM_BEAMS) -> np.ndarray:
    """Beam angles (rad): ``linspace(-FOV/2, FOV/2, 450)`` with FOV = 449 * 0.5 deg."""
    half = np.deg2rad((num_beams - 1) * 0.5) / 2
    return np.linspace(-half, half, num_beams).astype(np.float32)


def read_scan_csv(path, num_beams: int = NUM_BEAMS):
    """``(seq int64 [S], time float64 [S], ranges float32 [S, 450])`` of a ``.csv`` (errors name the line)."""
    require_file(path)
    with open(path) as f:
        lines = f.read().splitlines()
    rows = [ln.split(",") for ln in lines if ln.strip()]
    if not rows:
        raise DataFormatError(path, "no scan in the file (empty scan file)")
    widths = np.array([len(r) for r in rows])
    bad = np.flatnonzero(widths != num_beams + 2)
    if len(bad):
        raise DataFormatError(path, f"expected {num_beams + 2} values (seq, time, {num_beams} ranges), "
                                    f"got {widths[bad[0]]}", line=int(bad[0]) + 1)
    try:
        table = np.array(rows, dtype=np.float64)
    except ValueError:
        for no, r in enumerate(rows, start=1):
            try:
                np.array(r, dtype=np.float64)
            except ValueError:
                raise DataFormatError(path, "non-numeric value", line=no) from None
        raise
    nan_rows = np.flatnonzero(np.isnan(table).any(1))
    if len(nan_rows):
        raise DataFormatError(path, "NaN in scan", line=int(nan_rows[0]) + 1)
    seq = table[:, 0].astype(np.int64)
    if (np.diff(seq) <= 0).any():
        raise DataFormatError(path, "sequence numbers are not increasing", line=int(np.flatnonzero(np.diff(seq) <= 0)[0]) + 2)
    return seq, table[:, 1], table[:, 2:].astype(np.float32)


def cache_path(base: str) -> str:
    return base + ".csv.npz"


def write_scan_cache(base: str) -> str:
    """Parse ``<base>.csv`` once and store it as ``<base>.csv.npz`` (what ``create_data.py drow`` does)."""
    seq, time, ranges = read_scan_csv(base + ".csv")
    np.savez(cache_path(base), seq=seq, time=time, ranges=ranges)
    return cache_path(base)


def load_scans(base: str):
    """Scans of a recording from the ``.npz`` cache when it is newer than the ``.csv``, else the csv."""
    cache = cache_path(base)
    if os.path.isfile(cache) and os.path.getmtime(cache) >= os.path.getmtime(base + ".csv"):
        with np.load(cache, allow_pickle=False) as z:
            return z["seq"], z["time"], z["ranges"]
    return read_scan_csv(base + ".csv")


def read_annotations(path) -> Dict[int, np.ndarray]:
    """``{seq: [[r, phi], ...] float32 [K, 2]}`` from a ``.wp``/``.wc``/``.wa`` file (``[]`` = nobody)."""
    require_file(path)
    out: Dict[int, np.ndarray] = {}
    with open(path) as f:
        for no, line in enumerate(f, start=1):
            if not line.strip():
                continue
            head, _, body = line.partition(",")
            try:
                seq = int(head)
                pairs = np.asarray(json.loads(body), dtype=np.float64).reshape(-1, 2)
            except (ValueError, TypeError):
                raise DataFormatError(path, "expected '<seq>,[[r, phi], ...]'", line=no) from None
            if not np.isfinite(pairs).all():
                raise DataFormatError(path, "NaN/inf in an annotation", line=no)
            out[seq] = pairs.astype(np.float32)
    return out


def read_odometry(path) -> Dict[str, np.ndarray]:
    """``seq [S]``, ``time [S]``, ``pose [S, 3]`` (x, y, phi) of a ``.odom2`` file."""
    require_file(path)
    try:
        table = np.loadtxt(path, delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as err:
        raise DataFormatError(path, f"expected 'seq, time, x, y, phi' lines ({err})") from None
    if table.shape[1] != 5:
        raise DataFormatError(path, f"expected 5 values per line, got {table.shape[1]}", line=1)
    return dict(seq=table[:, 0].astype(np.int64), time=table[:, 1], pose=table[:, 2:5])


@DATASETS.register()
class DROWDataset(SkipBadFrames, BaseDataset):
    """Annotated DROW scans with temporal context.

    Args:
        data_root: folder with ``train/``, ``val/``, ``test/``.
        split: which folder (the official split by recording).
        num_scans / scan_stride: temporal input (DR-SPAAM: 10 scans, stride 1).
        classes: which annotation files give ``gt_centers`` (default persons only, as DR-SPAAM).
        with_odometry: add ``meta['odometry'] [T, 3]`` (x, y, phi of each input scan; nearest reading).
    """

    CLASSES = ("person",)

    def __init__(self, data_root: str, split: str = "train", num_scans: int = 1, scan_stride: int = 1,
                 classes: Sequence[str] = ("person",), with_odometry: bool = False, skip_bad: bool = False,
                 pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        known = dict(ANNOTATION_FILES)
        unknown = [c for c in classes if c not in known]
        if unknown:
            raise KeyError(f"DROWDataset: unknown classes {unknown}; known: {list(known)}")
        self.CLASSES = tuple(classes)
        self.num_scans, self.scan_stride, self.with_odometry = num_scans, scan_stride, with_odometry
        self.skip_bad = skip_bad
        folder = os.path.join(str(data_root), split)
        files = sorted(glob.glob(os.path.join(folder, "*.csv")))
        if not files:
            raise DataFormatError(folder, f"no DROW recording (*.csv) in split {split!r}")
        self.recordings: List[Dict] = []
        self.index: List[tuple] = []
        for csv_path in files:
            rec = self._load_recording(csv_path[:-len(".csv")])
            self.index += [(len(self.recordings), i) for i in rec["annotated"]]
            self.recordings.append(rec)
        self.angles = drow_angles()

    def _load_recording(self, base: str) -> Dict:
        seq, time, ranges = load_scans(base)
        anns = {c: read_annotations(base + ext) for c, ext in ANNOTATION_FILES if c in self.CLASSES}
        first = anns[self.CLASSES[0]]
        for c, a in anns.items():
            if sorted(a) != sorted(first):
                raise DataFormatError(base + dict(ANNOTATION_FILES)[c],
                                      f"annotates other scans than {base + dict(ANNOTATION_FILES)[self.CLASSES[0]]}")
        ann_seq = np.array(sorted(first), dtype=np.int64)
        pos = np.searchsorted(seq, ann_seq)
        ok = (pos < len(seq)) & (seq[np.minimum(pos, len(seq) - 1)] == ann_seq)
        if not ok.all():
            raise DataFormatError(base + dict(ANNOTATION_FILES)[self.CLASSES[0]],
                                  f"annotated scan {int(ann_seq[~ok][0])} is not in {base}.csv")
        rec = dict(base=base, seq=seq, time=time, ranges=ranges, anns=anns, ann_seq=ann_seq, annotated=pos.tolist())
        if self.with_odometry:
            rec["odom"] = read_odometry(base + ".odom2")
        return rec

    def __len__(self) -> int:
        return len(self.index)

    def get_sample(self, index: int) -> Dict:
        r, i = self.index[index]
        rec = self.recordings[r]
        picks = np.clip(i - self.scan_stride * np.arange(self.num_scans)[::-1], 0, None)
        seq = int(rec["seq"][i])
        centers, labels = [], []
        for k, c in enumerate(self.CLASSES):
            rphi = rec["anns"][c][seq]
            centers.append(np.stack([rphi[:, 0] * np.cos(rphi[:, 1]), rphi[:, 0] * np.sin(rphi[:, 1])], axis=1))
            labels.append(np.full(len(rphi), k, dtype=np.int64))
        meta = dict(dataset="drow", recording=os.path.basename(rec["base"]), seq=seq, frame_id=f"{os.path.basename(rec['base'])}/{seq}",
                    timestamp=float(rec["time"][i]), scan_seqs=rec["seq"][picks])
        if self.with_odometry:
            od = rec["odom"]
            j = np.clip(np.searchsorted(od["time"], rec["time"][picks]), 0, len(od["time"]) - 1)
            meta["odometry"] = od["pose"][j]
        return dict(scans=rec["ranges"][picks].copy(), scan_angles=self.angles.copy(),
                    gt_centers=np.concatenate(centers).astype(np.float32), gt_labels=np.concatenate(labels), meta=meta)
