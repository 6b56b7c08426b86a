"""PredictionDump: every test prediction written in its benchmark's own result format (``tools/test.py --dump``).

A metric that computes nothing: added to the test evaluators, it sees each batch's predictions and
writes them under ``out_dir`` while the real metrics are computed as usual. The format follows from
the prediction and the sample's ``meta``:

========================================  ==============================================================
prediction / sample                       files under ``out_dir``
========================================  ==============================================================
3D boxes, KITTI sample (``calib``)        ``kitti/<frame_id>.txt``: label_2 lines + score, camera frame
3D boxes, nuScenes (``sample_token``)     ``nuscenes/results_nusc.json``: the official results JSON
``centers [K, 2]`` + ``scores``           ``detections/<sequence>/<frame>.txt`` and ``groundtruth/...``
                                          (DROW / DR-SPAAM text format, laser frame)
``pts_semantic_mask``, ScanNet            ``scannet/<scene_id>.txt``: NYU40 id per point
``pts_semantic_mask``, other              ``seg/<sample_id>.txt``: class index per point
3D boxes, other                           ``boxes/<sample_id>.json``: LiDAR-frame boxes, scores, labels
========================================  ==============================================================

Under ``torchrun`` every rank writes the files of its own samples; the nuScenes records are gathered
like any metric's and rank 0 writes the one JSON. :func:`read_dumped_prediction` reads a sample's
prediction back from such a folder (``tools/visualize.py --dump``).
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..registry import METRICS
from .base import BaseMetric
from .detection_ap import BOX_KEYS, LABEL_KEYS, SCORE_KEYS, get_field, to_numpy
from ..datasets.io.errors import DataFormatError
from .box_result_writer import read_box_results
from .laser2d_result_writer import read_laser2d_results
from .seg_result_writer import read_label_file
from ..datasets.kitti_label import camera_boxes_to_lidar, read_kitti_label
from ..datasets.nuscenes_geometry import global_boxes_to_lidar
from .nuscenes_result_writer import read_nuscenes_results
from ..datasets.scannet_classes import SEG_NYU40_IDS, map_nyu40
from .box_result_writer import write_box_results
from .kitti_result_writer import predictions_to_kitti_annos, write_kitti_results
from .laser2d_result_writer import write_laser2d_results
from .nuscenes_result_writer import predictions_to_nuscenes_records
from .seg_result_writer import write_label_file
from ..datasets.scannet_classes import benchmark_to_nyu40
from ..utils.dist import is_main_process
from .nuscenes_result_writer import write_nuscenes_results

LASER_VISIBLE_POINTS = 5       # a JRDB person is visible to the laser with >= 5 points within 0.5 m
NUSCENES_FILE = os.path.join("nuscenes", "results_nusc.json")


def _safe(name: str, what: str) -> str:
    parts = str(name).replace("\\", "/").split("/")
    if not name or os.path.isabs(str(name)) or any(p in ("", ".", "..") for p in parts):
        raise ValueError(f"PredictionDump: {what} {name!r} cannot be used as a file name")
    return os.path.join(*parts)


def sample_id(meta: Dict[str, Any]) -> str:
    """The file name of a sample: ``scene_id``, ``sample_idx`` (6 digits), ``frame_id`` or the index."""
    for key in ("scene_id", "sample_idx", "frame_id", "index"):
        if key in meta:
            v = meta[key]
            return _safe(f"{int(v):06d}" if isinstance(v, (int, np.integer)) else str(v), key)
    raise KeyError(f"PredictionDump: meta has none of scene_id / sample_idx / frame_id / index (keys: {sorted(meta)})")


def laser_frame(meta: Dict[str, Any]) -> Tuple[str, str]:
    """``(sequence, frame)`` of a 2D laser sample: JRDB (``sequence``, ``frame``), DROW (``recording``,
    ``seq``), the synthetic worlds (``seq_id``, ``frame_id``); frames as 6 digits."""
    seq = next((meta[k] for k in ("sequence", "recording", "seq_id") if k in meta), None)
    frame = next((meta[k] for k in ("frame", "seq", "frame_id") if k in meta), None)
    if seq is None or frame is None:
        return "all", sample_id(meta)
    seq = f"{int(seq):04d}" if isinstance(seq, (int, np.integer)) else str(seq)
    frame = f"{int(frame):06d}" if isinstance(frame, (int, np.integer)) else str(frame).split("/")[-1]
    return _safe(seq, "sequence"), _safe(frame, "frame")


def dump_kind(pred: Dict[str, Any], meta: Dict[str, Any]) -> str:
    """Which format a prediction is written in: kitti, nuscenes, laser2d, scannet, seg or boxes."""
    if "centers" in pred:
        return "laser2d"
    if "pts_semantic_mask" in pred:
        return "scannet" if meta.get("dataset") == "scannet" else "seg"
    if not any(k in pred for k in BOX_KEYS):
        raise KeyError(f"PredictionDump: no known prediction keys (centers, pts_semantic_mask, {', '.join(BOX_KEYS)}); "
                       f"got {sorted(pred)}")
    if meta.get("dataset") == "kitti" and "calib" in meta:
        return "kitti"
    if "sample_token" in meta and "lidar2global" in meta:
        return "nuscenes"
    return "boxes"


def laser_occluded(meta: Dict[str, Any], num_gt: int) -> np.ndarray:
    """Occluded flags ``[M]`` of a sample's ground-truth centres (1: not visible to the laser)."""
    if "visible" in meta and len(meta["visible"]) == num_gt:
        return (~np.asarray(meta["visible"], dtype=bool)).astype(np.int64)
    if "gt_num_laser_points" in meta and len(meta["gt_num_laser_points"]) == num_gt:
        return (np.asarray(meta["gt_num_laser_points"]) < LASER_VISIBLE_POINTS).astype(np.int64)
    return np.zeros(num_gt, dtype=np.int64)


def _boxes(pred: Dict[str, Any], max_boxes: Optional[int] = None):
    scores = get_field(pred, SCORE_KEYS, what="scores").astype(np.float64).reshape(-1)
    order = np.argsort(-scores, kind="stable")[:max_boxes]
    boxes = get_field(pred, BOX_KEYS, what="boxes").astype(np.float64)
    boxes = boxes.reshape(len(scores), -1)[order] if len(scores) else np.zeros((0, 7))
    labels = get_field(pred, LABEL_KEYS, what="labels").astype(np.int64).reshape(-1)[order]
    return boxes, scores[order], labels


@METRICS.register()
class PredictionDump(BaseMetric):
    """Write predictions under ``out_dir`` (module docstring); ``compute`` returns no value.

    ``classes`` names the box labels (default: ``meta['classes']`` where a dataset gives it);
    ``max_boxes_per_sample`` caps the nuScenes records per sample (the devkit's limit, top scores kept).
    """

    def __init__(self, out_dir: str, classes: Optional[Sequence[str]] = None, max_boxes_per_sample: int = 500):
        super().__init__()
        self.out_dir = str(out_dir)
        self.classes = tuple(classes) if classes is not None else None
        self.max_boxes = int(max_boxes_per_sample)

    def _classes(self, meta: Dict[str, Any]) -> Sequence[str]:
        classes = self.classes or meta.get("classes")
        if not classes:
            raise ValueError("PredictionDump: box labels need class names (pass classes=[...]); "
                             f"sample {sample_id(meta)} has no meta['classes']")
        return classes

    def process(self, predictions: List[Dict[str, Any]], batch: Dict[str, Any]) -> None:
        metas = batch.get("meta") or [dict(index=i) for i in range(len(predictions))]
        if len(metas) != len(predictions):
            raise ValueError(f"PredictionDump: {len(predictions)} predictions for {len(metas)} samples")
        for i, (pred, meta) in enumerate(zip(predictions, metas)):
            kind = dump_kind(pred, meta)
            if kind == "laser2d":
                seq, frame = laser_frame(meta)
                centers = to_numpy(pred["centers"]).reshape(-1, 2)
                write_laser2d_results(os.path.join(self.out_dir, "detections", seq, frame + ".txt"), centers,
                                      to_numpy(pred["scores"]).reshape(-1))
                gt = to_numpy(batch["gt_centers"][i]).reshape(-1, 2) if "gt_centers" in batch else np.zeros((0, 2))
                write_laser2d_results(os.path.join(self.out_dir, "groundtruth", seq, frame + ".txt"), gt,
                                      occluded=laser_occluded(meta, len(gt)))
            elif kind in ("scannet", "seg"):

                labels = to_numpy(pred["pts_semantic_mask"]).reshape(-1)
                write_label_file(os.path.join(self.out_dir, kind, sample_id(meta) + ".txt"),
                                 benchmark_to_nyu40(labels) if kind == "scannet" else labels.astype(np.int64))
            elif kind == "kitti":
                boxes, scores, labels = _boxes(pred)
                annos = predictions_to_kitti_annos(boxes, scores, labels, self._classes(meta), meta["calib"],
                                                   meta.get("image_shape"))
                write_kitti_results(os.path.join(self.out_dir, "kitti"), _safe(meta["frame_id"], "frame_id"), annos)
            elif kind == "nuscenes":
                boxes, scores, labels = _boxes(pred, self.max_boxes)
                self.results.append((meta["sample_token"], predictions_to_nuscenes_records(
                    meta["sample_token"], boxes, scores, labels, self._classes(meta), meta["lidar2global"])))
            else:
                boxes, scores, labels = _boxes(pred)
                write_box_results(os.path.join(self.out_dir, "boxes", sample_id(meta) + ".json"), boxes, scores,
                                  labels, self._classes(meta))

    def compute(self, results) -> Dict[str, float]:
        if results and is_main_process():
            path = os.path.join(self.out_dir, NUSCENES_FILE)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            write_nuscenes_results(path, {token: records for token, records in results})
        return {}


def _label_indices(names, classes: Sequence[str], path: str) -> np.ndarray:
    lower = [c.lower() for c in classes]
    out = []
    for n in names:
        if str(n).lower() not in lower:
            raise DataFormatError(path, f"class {n!r} is not one of {list(classes)}")
        out.append(lower.index(str(n).lower()))
    return np.asarray(out, dtype=np.int64)


def read_dumped_prediction(dump_dir: str, meta: Dict[str, Any], classes: Optional[Sequence[str]] = None
                           ) -> Dict[str, Any]:
    """A sample's prediction from a ``--dump`` folder, as the model returned it (boxes in the LiDAR frame):
    ``boxes_3d / scores_3d / labels_3d``, ``centers / scores`` or ``pts_semantic_mask``.

    Looks for the sample's file in each format; KITTI boxes are converted back from the camera frame
    with ``meta['calib']``, nuScenes records from the global frame with ``meta['lidar2global']``.
    ScanNet NYU40 ids are mapped back to class indices. Raises FileNotFoundError naming the paths tried.
    """

    classes = classes or meta.get("classes")
    tried = []
    if meta.get("dataset") == "kitti" and "calib" in meta:
        path = os.path.join(dump_dir, "kitti", _safe(meta["frame_id"], "frame_id") + ".txt")
        tried.append(path)
        if os.path.isfile(path):

            annos = read_kitti_label(path)
            boxes = camera_boxes_to_lidar(annos["dimensions"], annos["location"], annos["rotation_y"], meta["calib"])
            return dict(boxes_3d=boxes.reshape(-1, 7), scores_3d=np.nan_to_num(annos["score"], nan=1.0),
                        labels_3d=_label_indices(annos["name"], classes or (), path))
    if "sample_token" in meta and "lidar2global" in meta:
        path = os.path.join(dump_dir, NUSCENES_FILE)
        tried.append(path)
        if os.path.isfile(path):

            recs = read_nuscenes_results(path).get(meta["sample_token"])
            if recs is not None:
                arr = lambda k, n: np.asarray([r[k] for r in recs], dtype=np.float64).reshape(-1, n)  # noqa: E731
                boxes = global_boxes_to_lidar(arr("translation", 3), arr("size", 3), arr("rotation", 4),
                                              arr("velocity", 2), np.linalg.inv(np.asarray(meta["lidar2global"])))
                return dict(boxes_3d=boxes, scores_3d=arr("detection_score", 1).reshape(-1),
                            labels_3d=_label_indices([r["detection_name"] for r in recs], classes or (), path))
    seq, frame = laser_frame(meta)
    path = os.path.join(dump_dir, "detections", seq, frame + ".txt")
    tried.append(path)
    if os.path.isfile(path):
        det = read_laser2d_results(path)
        return dict(centers=det["centers"], scores=det["scores"])
    name = sample_id(meta)
    for kind in ("scannet", "seg"):
        path = os.path.join(dump_dir, kind, name + ".txt")
        tried.append(path)
        if os.path.isfile(path):

            labels = read_label_file(path)
            return dict(pts_semantic_mask=map_nyu40(labels, SEG_NYU40_IDS) if kind == "scannet" else labels)
    path = os.path.join(dump_dir, "boxes", name + ".json")
    tried.append(path)
    if os.path.isfile(path):
        doc = read_box_results(path)
        labels = doc["labels_3d"]
        if classes is not None:  # the file's names may be ordered differently from the caller's
            labels = _label_indices([doc["class_names"][i] for i in labels], classes, path)
        return dict(boxes_3d=doc["boxes_3d"], scores_3d=doc["scores_3d"], labels_3d=labels)
    raise FileNotFoundError(f"no dumped prediction for sample {name} in {dump_dir} (tried {', '.join(tried)})")


def class_names_from_cfg(cfg: Dict[str, Any]) -> Optional[List[str]]:
    """The names that a config's box labels index: ``model.class_names``, else the test (val) evaluator's
    ``classes`` / ``class_names``, else the test dataset's ``classes`` (None when the config has none)."""
    model = cfg.get("model") or {}
    if model.get("class_names"):
        return list(model["class_names"])
    ev = cfg.get("test_evaluator") or cfg.get("val_evaluator") or []
    for e in ev if isinstance(ev, (list, tuple)) else [ev]:
        for key in ("classes", "class_names"):
            if e.get(key):
                return list(e[key])
    loader = cfg.get("test_dataloader") or cfg.get("val_dataloader") or {}
    ds = loader.get("dataset") or {}
    return list(ds["classes"]) if ds.get("classes") else None
