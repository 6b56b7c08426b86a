"""Train a 2D-laser detector on pseudo-labels instead of annotations (thesis 5.4).

``PseudoLabelDataset`` wraps any dataset whose samples carry a 2D-laser scan, camera calibration and
image person boxes (Sim3DLidar, JRDB) and replaces the supervision of each sample:

* ``gt_centers`` <- the pseudo person centres (those with >= ``min_points`` supporting beams);
* ``cls_target [P]`` (1 person, 0 background, -1 ignored) and ``reg_mask [P]`` for the last scan,
  which DROW / DR-SPAAM use instead of their own distance rule (see ``Laser2DDetector.loss``);
* the annotations move to ``meta['annotated_centers']`` (for TPR / TNR, never for training).

Labels come from the image boxes on the fly, or from a JSON written by ``tools/pseudo_label.py``
(``labels_file``), so a robot can label once and train many times.
"""
from __future__ import annotations

import json
from typing import Any, Dict, Optional

import numpy as np

from ..datasets.base import BaseDataset
from ..registry import DATASETS, build
from .frame_labels import TargetConfig, label_sample
from .pseudo_labels import PseudoLabelConfig, pseudo_label_targets, scan_to_xy
import torch


def frame_key(meta: Dict[str, Any], index: int) -> str:
    """Key of a frame in a labels file: JRDB's ``seq/frame`` or Sim3DLidar's ``seq/frame``."""
    if "frame_id" in meta and isinstance(meta["frame_id"], str):
        return meta["frame_id"]
    if "seq_id" in meta:
        return f"{int(meta['seq_id']):04d}/{int(meta['frame_id']):06d}"
    return f"{index:06d}"


@DATASETS.register()
class PseudoLabelDataset(BaseDataset):
    """Pseudo-label supervision over ``dataset`` (a DATASETS config or instance); see module docstring.

    Args:
        source: 'detections' (the image detector's boxes) or 'annotations' (2D GT boxes, ablation).
        pseudo_label: ``PseudoLabelConfig`` fields (T_c, T_AR, T_o, ...).
        pos_radius / reg_radius / min_points: target rule (0.4 m, 0.8 m, 5 points).
        labels_file: JSON from ``tools/pseudo_label.py``; frames missing from it raise ``KeyError``.
        drop_points: drop the 3D cloud and its masks (2D detectors do not read them).
        cache: keep labelled samples in memory (small synthetic runs re-read the same frames).
    """

    def __init__(self, dataset, source: str = "detections", pseudo_label: Optional[dict] = None,
                 pos_radius: float = 0.4, reg_radius: float = 0.8, min_points: int = 5,
                 labels_file: Optional[str] = None, jrdb_laser_z: float = -0.5, drop_points: bool = True,
                 cache: bool = False, pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self.dataset = build(dataset, DATASETS) if isinstance(dataset, dict) else dataset
        self.CLASSES = getattr(self.dataset, "CLASSES", ("pedestrian",))
        try:
            self.cfg = PseudoLabelConfig(**(pseudo_label or {}))
        except TypeError as err:
            raise KeyError(f"PseudoLabelDataset: bad pseudo_label key ({err}); fields: "
                           f"{sorted(PseudoLabelConfig.__dataclass_fields__)}") from None
        self.source, self.jrdb_laser_z = source, jrdb_laser_z
        self.targets = TargetConfig(pos_radius, reg_radius, min_points)
        self.labels_file = labels_file
        self.drop_points = drop_points
        self._cache: Optional[Dict[int, Dict[str, Any]]] = {} if cache else None
        self.labels = None
        if labels_file is not None:
            with open(labels_file) as f:
                doc = json.load(f)
            if "pseudo_labels" not in doc:
                raise KeyError(f"{labels_file}: no top-level 'pseudo_labels' (write it with tools/pseudo_label.py)")
            self.labels = doc["pseudo_labels"]

    def __len__(self) -> int:
        return len(self.dataset)

    def _from_file(self, sample: Dict[str, Any], index: int):
        key = frame_key(sample.get("meta", {}), index)
        if key not in self.labels:
            raise KeyError(f"{self.labels_file}: no pseudo-labels for frame {key!r}")
        entry = self.labels[key]
        centers = np.asarray(entry["centers"], dtype=np.float32).reshape(-1, 2)
        background = np.zeros(np.asarray(sample["scan_angles"]).shape[0], dtype=bool)
        background[np.asarray(entry["background"], dtype=np.int64)] = True
        xy = scan_to_xy(torch.as_tensor(np.asarray(sample["scans"], dtype=np.float32)[-1]),
                        torch.as_tensor(np.asarray(sample["scan_angles"], dtype=np.float32)))
        cls, reg_mask, _ = pseudo_label_targets(xy, torch.as_tensor(centers), torch.as_tensor(background),
                                                self.targets.pos_radius, self.targets.reg_radius,
                                                self.targets.min_points)
        return centers, cls.numpy(), reg_mask.numpy()

    def get_sample(self, index: int) -> Dict[str, Any]:
        if self._cache is not None and index in self._cache:
            return dict(self._cache[index])
        sample = dict(self.dataset[index])
        if self.drop_points:
            for key in ("points", "pts_semantic_mask", "pts_instance_mask"):
                sample.pop(key, None)
        meta = dict(sample.get("meta", {}))
        if self.labels is not None:
            centers, cls, reg_mask = self._from_file(sample, index)
        else:
            fl = label_sample(sample, self.source, self.cfg, self.targets, self.jrdb_laser_z)
            centers, cls, reg_mask = fl.centers, fl.cls, fl.reg_mask
        meta["annotated_centers"] = np.asarray(sample.get("gt_centers", np.zeros((0, 2))), dtype=np.float32)
        sample.update(gt_centers=centers.astype(np.float32), cls_target=cls.astype(np.int64),
                      reg_mask=reg_mask.astype(bool), meta=meta)
        if self._cache is not None:
            self._cache[index] = dict(sample)
        return sample
