"""Batch collation (the batch contract of docs/architecture.md): points concatenated with a leading batch column.

``points [N_i, 3 + C]`` per sample becomes ``points [sum N_i, 4 + C]`` (batch, x, y, z, ...), and
``offsets int64 [B + 1]`` gives where each sample's rows start (sample i is rows
``offsets[i]:offsets[i + 1]``); ``batch_size`` is the number of samples.
Per-point arrays listed in ``POINTWISE_KEYS`` are concatenated in the same order. Arrays of the same
shape in every sample (``scans``, images, voxel grids) are stacked; everything else (boxes, labels,
meta) stays a list with one entry per sample.
"""
from __future__ import annotations

from typing import Any, Dict, List

import numpy as np
import torch

POINTWISE_KEYS = ("pts_semantic_mask", "pts_instance_mask")
LIST_KEYS = ("gt_boxes", "gt_labels", "gt_centers", "gt_bboxes_2d", "meta")


def _as_tensor(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(x))
    return x


def collate(samples: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Collate a list of sample dicts into one batch dict (see module docstring)."""
    if not samples:
        raise ValueError("collate() got an empty list of samples")
    batch: Dict[str, Any] = {"batch_size": len(samples)}
    keys = list(samples[0].keys())
    for key in keys:
        values = [_as_tensor(s.get(key)) for s in samples]
        if key == "points":
            cols = []
            for i, v in enumerate(values):
                v = torch.as_tensor(v, dtype=torch.float32)
                cols.append(torch.cat([torch.full((v.shape[0], 1), float(i), dtype=v.dtype), v], dim=1))
            batch["points"] = torch.cat(cols, dim=0)
            batch["offsets"] = torch.tensor([0] + [len(c) for c in cols], dtype=torch.long).cumsum(0)
        elif key in POINTWISE_KEYS:
            batch[key] = torch.cat([torch.as_tensor(v) for v in values], dim=0)
        elif key in LIST_KEYS:
            batch[key] = values
        elif all(isinstance(v, torch.Tensor) for v in values) and len({tuple(v.shape) for v in values}) == 1:
            batch[key] = torch.stack(values, dim=0)
        else:
            batch[key] = values
    return batch


def move_to(batch: Any, device: torch.device) -> Any:
    """Move every tensor in a (nested) batch to ``device``."""
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, dict):
        return {k: move_to(v, device) for k, v in batch.items()}
    if isinstance(batch, list):
        return [move_to(v, device) for v in batch]
    if isinstance(batch, tuple):
        return tuple(move_to(v, device) for v in batch)
    return batch
