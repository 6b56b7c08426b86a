"""Build the ground-truth database that :class:`ObjectSample` draws from (run by tools/create_data.py)."""
from __future__ import annotations

import os
from typing import Dict, List

import numpy as np
import torch

from ..io.bin_reader import write_points_bin
from ...utils import strict_json
from ...utils.progress import track
from ...ops.boxes import points_in_boxes


def kitti_difficulty(annos: Dict, keep: np.ndarray) -> np.ndarray:
    """KITTI difficulty per kept object: 0 easy, 1 moderate, 2 hard, -1 none of them."""
    height = annos["bbox"][keep, 3] - annos["bbox"][keep, 1]
    occ, trunc = annos["occluded"][keep], annos["truncated"][keep]
    out = np.full(len(height), -1, dtype=np.int64)
    for level, (h, o, t) in reversed(list(enumerate(zip((40, 25, 25), (0, 1, 2), (0.15, 0.3, 0.5))))):
        out[(height >= h) & (occ <= o) & (trunc <= t)] = level
    return out


def create_gt_database(dataset, root: str, prefix: str) -> str:
    """Write every labelled object's points (relative to its box centre) and the JSON index.

    ``dataset`` yields samples (docs/architecture.md) with ``points``, ``gt_boxes`` and ``gt_labels`` (no
    pipeline); KITTI samples also give difficulties from ``meta['annos']``. Returns the index path.
    """

    db_dir = os.path.join(root, f"{prefix}_gt_database")
    os.makedirs(db_dir, exist_ok=True)
    infos: Dict[str, List[dict]] = {c: [] for c in dataset.CLASSES}
    for i in track(range(len(dataset)), "GT database"):
        s = dataset.get_sample(i)
        boxes, labels, pts = s["gt_boxes"], s["gt_labels"], s["points"]
        if len(boxes) == 0:
            continue
        inside = points_in_boxes(torch.from_numpy(pts[:, :3].copy()), torch.from_numpy(boxes[:, :7].copy())).numpy()
        meta = s.get("meta", {})
        diff = np.full(len(boxes), -1, dtype=np.int64)
        if "annos" in meta:
            keep = np.isin(meta["annos"]["name"], dataset.CLASSES)
            diff = kitti_difficulty(meta["annos"], keep)
        fid = str(meta.get("frame_id", i))
        for j in range(len(boxes)):
            cls = dataset.CLASSES[int(labels[j])]
            obj = pts[inside[:, j]].copy()
            obj[:, :3] -= boxes[j, :3]
            rel = os.path.join(f"{prefix}_gt_database", f"{fid}_{cls}_{j}.bin")
            write_points_bin(os.path.join(root, rel), obj)
            infos[cls].append(dict(path=rel, box=[float(v) for v in boxes[j]], num_points=int(len(obj)),
                                   difficulty=int(diff[j]), frame_id=fid))
    path = os.path.join(root, f"{prefix}_dbinfos_train.json")
    with open(path, "w") as f:
        strict_json.dump(infos, f)
    return path
