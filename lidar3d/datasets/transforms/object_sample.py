"""ObjectSample: ground-truth database sampling ("copy-paste" of labelled objects between scenes).

``tools/create_data.py kitti|nuscenes --root R`` writes ``R/<prefix>_gt_database/*.bin`` (the points of
each training object, relative to its box centre) and ``R/<prefix>_dbinfos_train.json``:
``{class: [{"path", "box": [7+], "num_points", "difficulty", "frame_id"}, ...]}``. At train time this
transform tops up each class to ``sample_groups[class]`` objects by drawing database objects that do not
overlap (BEV) any box already in the scene, removes the scene points inside the pasted boxes and adds
the objects' points.
"""
from __future__ import annotations

import json
import os
from typing import Dict, Optional, Sequence

import numpy as np
import torch

from ...registry import TRANSFORMS
from ..io.bin_reader import read_points_bin
from ..io.errors import require_file
from .sample_selection import SeededTransform
from ...ops.boxes import box_iou_bev, points_in_boxes


@TRANSFORMS.register()
class ObjectSample(SeededTransform):
    """Paste database objects into the scene.

    Args:
        db_info_path: the ``*_dbinfos_train.json`` index.
        classes: label space (``gt_labels`` index into it).
        sample_groups: wanted number of objects per class after sampling, e.g. ``dict(Car=15)``.
        min_points: database objects with fewer points are never drawn, e.g. ``dict(Car=5)``.
        max_difficulty: keep database objects of KITTI difficulty 0..max_difficulty (objects fitting no
            KITTI level, difficulty -1, are dropped); a negative value keeps every object (nuScenes).
        num_point_features: floats per database point (must match the scene's points).
    """

    def __init__(self, db_info_path: str, classes: Sequence[str], sample_groups: Dict[str, int],
                 min_points: Optional[Dict[str, int]] = None, max_difficulty: int = 2,
                 num_point_features: int = 4, data_root: Optional[str] = None, seed: Optional[int] = None):
        super().__init__(seed)
        require_file(db_info_path)
        with open(db_info_path) as f:
            infos = json.load(f)
        self.root = data_root or os.path.dirname(os.path.abspath(db_info_path))
        self.classes = tuple(classes)
        self.sample_groups = dict(sample_groups)
        self.num_point_features = num_point_features
        min_points = min_points or {}
        self.db = {}
        for cls in self.sample_groups:
            pool = [e for e in infos.get(cls, []) if e["num_points"] >= min_points.get(cls, 1)
                    and (max_difficulty < 0 or 0 <= e.get("difficulty", -1) <= max_difficulty)]
            self.db[cls] = pool

    def __call__(self, sample: dict) -> dict:
        rng = self.rng(sample)
        boxes = sample.get("gt_boxes", np.zeros((0, 7), np.float32))
        labels = sample.get("gt_labels", np.zeros(0, np.int64))
        width = boxes.shape[1] if boxes.ndim == 2 else 7
        new_boxes, new_labels, new_points = [], [], []
        placed = boxes[:, :7].astype(np.float64)
        for cls, want in self.sample_groups.items():
            pool = self.db[cls]
            have = int((labels == self.classes.index(cls)).sum())
            need = min(want - have, len(pool))
            if need <= 0:
                continue
            picks = [pool[i] for i in rng.choice(len(pool), size=need, replace=False)]
            cand = np.array([p["box"][:7] for p in picks], dtype=np.float64)
            all_boxes = torch.from_numpy(np.concatenate([placed, cand]))
            iou = box_iou_bev(torch.from_numpy(cand), all_boxes).numpy()          # [K, E + K]
            e = len(placed)
            accepted = []
            for k in range(len(cand)):          # at most sample_groups[cls] candidates
                clash = iou[k, :e] > 0
                if clash.any() or (accepted and (iou[k, [e + a for a in accepted]] > 0).any()):
                    continue
                accepted.append(k)
            for k in accepted:
                p = picks[k]
                pts = read_points_bin(os.path.join(self.root, p["path"]), num_features=self.num_point_features,
                                      allow_empty=True).copy()
                pts[:, :3] += cand[k, :3].astype(np.float32)
                new_points.append(pts)
                box = np.zeros(width, dtype=np.float32)
                box[:min(width, len(p["box"]))] = p["box"][:width]
                new_boxes.append(box)
                new_labels.append(self.classes.index(cls))
            placed = np.concatenate([placed, cand[accepted]]) if accepted else placed
        if not new_boxes:
            return sample
        pasted = np.stack(new_boxes)
        inside = points_in_boxes(torch.from_numpy(sample["points"][:, :3].copy()),
                                 torch.from_numpy(pasted[:, :7].copy())).numpy().any(1)
        keep = ~inside
        sample["points"] = np.concatenate([sample["points"][keep]] + [p[:, :sample["points"].shape[1]] for p in new_points])
        for key in ("pts_semantic_mask", "pts_instance_mask"):
            sample.pop(key, None)   # pasted points carry no per-point labels
        sample["gt_boxes"] = np.concatenate([boxes.astype(np.float32), pasted]).astype(np.float32)
        sample["gt_labels"] = np.concatenate([labels, np.asarray(new_labels, dtype=np.int64)])
        return sample
