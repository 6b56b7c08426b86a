"""ScanNet v2 scene files (the raw release layout) and the targets derived from them.

::

    scans/<scene>/<scene>_vh_clean_2.ply                 mesh vertices: x, y, z, red, green, blue(, alpha)
    scans/<scene>/<scene>_vh_clean_2.labels.ply          same vertices with a NYU40 ``label``
    scans/<scene>/<scene>_vh_clean_2.0.010000.segs.json  ``segIndices``: over-segment id per vertex
    scans/<scene>/<scene>.aggregation.json               ``segGroups``: objects as lists of segments
    scans/<scene>/<scene>.txt                            ``axisAlignment = <16 floats>`` (row-major 4x4)
"""
from __future__ import annotations

import csv
import json
import os
from typing import Dict, Optional

import numpy as np

from .io.errors import DataFormatError, require_file
from .io.ply_reader import read_ply_vertices
from .scannet_classes import DET_NYU40_IDS, map_nyu40
from .io.bin_reader import write_points_bin


def read_axis_alignment(path) -> np.ndarray:
    """The 4x4 ``axisAlignment`` matrix of a scene ``.txt`` (identity when the file has none)."""
    require_file(path)
    with open(path) as f:
        for no, line in enumerate(f, start=1):
            if line.strip().startswith("axisAlignment"):
                try:
                    vals = [float(v) for v in line.split("=", 1)[1].split()]
                except (ValueError, IndexError):
                    raise DataFormatError(path, "axisAlignment values are not numbers", line=no) from None
                if len(vals) != 16:
                    raise DataFormatError(path, f"axisAlignment has {len(vals)} values, expected 16", line=no)
                return np.asarray(vals, dtype=np.float64).reshape(4, 4)
    return np.eye(4)


def _read_json(path):
    require_file(path)
    try:
        with open(path) as f:
            return json.load(f)
    except json.JSONDecodeError as err:
        raise DataFormatError(path, f"invalid JSON: {err.msg}", line=err.lineno) from None


def read_label_map(tsv_path) -> Dict[str, int]:
    """Raw category -> NYU40 id from ``scannetv2-labels.combined.tsv`` (columns ``raw_category``, ``nyu40id``)."""
    require_file(tsv_path)
    out = {}
    with open(tsv_path) as f:
        for no, row in enumerate(csv.DictReader(f, delimiter="\t"), start=2):
            try:
                out[row["raw_category"]] = int(row["nyu40id"])
            except (KeyError, ValueError):
                raise DataFormatError(tsv_path, "needs integer 'nyu40id' and a 'raw_category' column", line=no) from None
    return out


def read_raw_scene(scene_dir: str, scene_id: Optional[str] = None, label_map: Optional[Dict[str, int]] = None) -> Dict:
    """Read one raw scene: ``points [N, 6]`` (x, y, z unaligned, r, g, b 0..255), ``nyu40 [N]``,
    ``instance [N]`` (0 = no object, k = the k-th segGroup), ``instance_nyu40 [K]`` and ``axis_align [4, 4]``.

    An object's class comes from its raw ``label`` through ``label_map`` when given, else from the
    majority NYU40 label of its vertices in ``*.labels.ply``.
    """
    scene_id = scene_id or os.path.basename(os.path.normpath(scene_dir))
    base = os.path.join(scene_dir, scene_id)
    mesh_path = base + "_vh_clean_2.ply"
    mesh = read_ply_vertices(mesh_path)
    for key in ("x", "y", "z", "red", "green", "blue"):
        if key not in mesh:
            raise DataFormatError(mesh_path, f"vertex property {key!r} missing")
    points = np.stack([mesh[k].astype(np.float32) for k in ("x", "y", "z", "red", "green", "blue")], axis=1)
    if not np.isfinite(points[:, :3]).all():
        raise DataFormatError(mesh_path, "vertices with NaN/inf coordinates")
    n = len(points)
    labels_path = base + "_vh_clean_2.labels.ply"
    labels = read_ply_vertices(labels_path)
    if "label" not in labels or len(labels["label"]) != n:
        raise DataFormatError(labels_path, f"needs a 'label' per vertex ({n} vertices)")
    nyu40 = labels["label"].astype(np.int64)
    segs_path = base + "_vh_clean_2.0.010000.segs.json"
    seg = np.asarray(_read_json(segs_path).get("segIndices", []), dtype=np.int64)
    if len(seg) != n:
        raise DataFormatError(segs_path, f"segIndices has {len(seg)} entries, the mesh has {n} vertices")
    agg_path = base + ".aggregation.json"
    groups = _read_json(agg_path).get("segGroups")
    if groups is None:
        raise DataFormatError(agg_path, "no 'segGroups'")
    seg_ids, seg_inverse = np.unique(seg, return_inverse=True)
    seg_to_inst = np.zeros(len(seg_ids), dtype=np.int64)
    inst_nyu40 = np.zeros(len(groups), dtype=np.int64)
    for k, g in enumerate(groups):         # one entry per annotated object
        segs = np.asarray(g["segments"], dtype=np.int64)
        idx = np.searchsorted(seg_ids, segs)
        ok = idx < len(seg_ids)
        ok[ok] = seg_ids[idx[ok]] == segs[ok]       # segments that no vertex uses are skipped
        seg_to_inst[idx[ok]] = k + 1
        if label_map is not None:
            if g.get("label") not in label_map:
                raise DataFormatError(agg_path, f"object {g.get('id')} has raw label {g.get('label')!r} not in the label map")
            inst_nyu40[k] = label_map[g["label"]]
    instance = seg_to_inst[seg_inverse]
    if label_map is None and len(groups):
        valid = instance > 0
        pair = np.bincount(instance[valid] * 41 + np.clip(nyu40[valid], 0, 40), minlength=(len(groups) + 1) * 41)
        inst_nyu40 = pair.reshape(len(groups) + 1, 41)[1:].argmax(1)
    axis_align = read_axis_alignment(base + ".txt") if os.path.isfile(base + ".txt") else np.eye(4)
    return dict(points=points, nyu40=nyu40, instance=instance, instance_nyu40=inst_nyu40, axis_align=axis_align)


def align_points(points: np.ndarray, axis_align: np.ndarray) -> np.ndarray:
    """Apply the 4x4 axis alignment to the xyz columns (features kept)."""
    out = points.copy()
    out[:, :3] = points[:, :3] @ axis_align[:3, :3].T.astype(points.dtype) + axis_align[:3, 3].astype(points.dtype)
    return out


def instance_boxes(xyz: np.ndarray, instance: np.ndarray, instance_nyu40: np.ndarray):
    """Axis-aligned boxes ``[M, 7]`` (yaw 0) and detection labels ``[M]`` of the objects of the 18
    detection classes; ``instance`` 0 = background, k = ``instance_nyu40[k - 1]``."""
    k = len(instance_nyu40)
    valid = instance > 0
    lo = np.full((k + 1, 3), np.inf)
    hi = np.full((k + 1, 3), -np.inf)
    np.minimum.at(lo, instance[valid], xyz[valid])
    np.maximum.at(hi, instance[valid], xyz[valid])
    det = map_nyu40(instance_nyu40, DET_NYU40_IDS)
    present = np.isfinite(lo[1:]).all(1) & (det >= 0)
    lo, hi = lo[1:][present], hi[1:][present]
    boxes = np.concatenate([(lo + hi) / 2, hi - lo, np.zeros((len(lo), 1))], axis=1)
    return boxes.astype(np.float32), det[present].astype(np.int64)


def write_preprocessed_scene(raw: Dict, out_root: str, scene_id: str) -> Dict:
    """Write one raw scene (from :func:`read_raw_scene`) in the preprocessed layout; returns its index entry."""

    for sub in ("points", "semantic_mask", "instance_mask"):
        os.makedirs(os.path.join(out_root, sub), exist_ok=True)
    write_points_bin(os.path.join(out_root, "points", f"{scene_id}.bin"), raw["points"])
    write_points_bin(os.path.join(out_root, "semantic_mask", f"{scene_id}.bin"), raw["nyu40"][:, None], dtype=np.int64)
    write_points_bin(os.path.join(out_root, "instance_mask", f"{scene_id}.bin"), raw["instance"][:, None], dtype=np.int64)
    aligned = align_points(raw["points"], raw["axis_align"])
    boxes, labels = instance_boxes(aligned[:, :3], raw["instance"], raw["instance_nyu40"])
    return dict(scene_id=scene_id, num_points=int(len(raw["points"])), axis_align_matrix=raw["axis_align"].tolist(),
                instance_nyu40=raw["instance_nyu40"].tolist(), gt_boxes=boxes.tolist(), gt_labels=labels.tolist())
