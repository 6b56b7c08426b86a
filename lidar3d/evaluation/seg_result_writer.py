"""Per-point segmentation results as text: one integer label per line, one line per point.

This is the ScanNet benchmark server's format (``<scene_id>.txt`` holding the NYU40 id of each vertex
of ``<scene_id>_vh_clean_2.ply``, in vertex order) and the project's generic one (class indices).
"""
from __future__ import annotations

import os

import numpy as np

from ..datasets.io.errors import DataFormatError, require_file


def write_label_file(path: str, labels) -> str:
    """Write ``labels [N]`` (integers) one per line (parent folders created); returns ``path``."""
    labels = np.asarray(labels).reshape(-1)
    if labels.size and not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"{path}: labels must be integers, got {labels.dtype}")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("".join(f"{v}\n" for v in labels.tolist()))
    return path


def read_label_file(path) -> np.ndarray:
    """Labels ``int64 [N]`` of a file written by :func:`write_label_file` (an empty file: no point)."""
    require_file(path)
    with open(path) as f:
        lines = f.read().split()
    try:
        return np.asarray([int(v) for v in lines], dtype=np.int64)
    except ValueError:
        bad = next(i for i, v in enumerate(lines) if not v.lstrip("-").isdigit())
        raise DataFormatError(path, f"label {lines[bad]!r} is not an integer", line=bad + 1) from None
