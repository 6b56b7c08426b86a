"""2D laser person detections as the DROW / DR-SPAAM evaluation reads them: KITTI-like text, one file per frame.

Each line has 17 space-separated fields, ``Pedestrian 0 <occluded> 0 0 0 0 0 0 0 0 0 <x> <y> 0 0 <score>``:
``x, y`` in metres in the laser frame, ``occluded`` (field 3) 1 for a ground-truth person with too few
laser points to be visible and 0 otherwise (always 0 for detections), ``score`` the detection score
(1 for ground truth). The published code writes the lines joined by newlines without a trailing one,
and an empty file for a frame without any; its reader splits on newlines, so this module does the same.
"""
from __future__ import annotations

import os
from typing import Dict, Optional

import numpy as np

from ..datasets.io.errors import DataFormatError, require_file

NUM_FIELDS = 17


def format_laser2d_lines(centers: np.ndarray, scores: Optional[np.ndarray] = None,
                         occluded: Optional[np.ndarray] = None) -> str:
    """The text of one frame's file: centres ``[K, 2]`` (m), scores ``[K]`` (default 1), occluded ``[K]``."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    k = len(centers)
    scores = np.ones(k) if scores is None else np.asarray(scores, dtype=np.float64).reshape(-1)
    occluded = np.zeros(k, dtype=np.int64) if occluded is None else np.asarray(occluded).astype(np.int64).reshape(-1)
    if len(scores) != k or len(occluded) != k:
        raise ValueError(f"laser2d results: {k} centres but {len(scores)} scores and {len(occluded)} occluded flags")
    if not (np.isfinite(centers).all() and np.isfinite(scores).all()):
        raise ValueError("laser2d results: NaN/inf in centres or scores")
    return "\n".join(f"Pedestrian 0 {o} 0 0 0 0 0 0 0 0 0 {x!r} {y!r} 0 0 {s!r}"
                     for (x, y), s, o in zip(centers.tolist(), scores.tolist(), occluded.tolist()))


def parse_laser2d_lines(text: str, path="<laser2d>") -> Dict[str, np.ndarray]:
    """Inverse of :func:`format_laser2d_lines`: ``centers [K, 2]``, ``scores [K]``, ``occluded [K]`` int64."""
    rows = []
    for no, line in enumerate(text.split("\n"), start=1):
        tok = line.split()
        if not tok:
            continue
        if len(tok) != NUM_FIELDS:
            raise DataFormatError(path, f"expected {NUM_FIELDS} fields, got {len(tok)}", line=no)
        try:
            rows.append((float(tok[12]), float(tok[13]), float(tok[16]), int(tok[2])))
        except ValueError:
            raise DataFormatError(path, f"non-numeric field in {line.strip()!r}", line=no) from None
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    return dict(centers=a[:, :2].astype(np.float32), scores=a[:, 2].astype(np.float32),
                occluded=a[:, 3].astype(np.int64))


def write_laser2d_results(path: str, centers, scores=None, occluded=None) -> str:
    """Write one frame's file (parent folders created); returns ``path``."""
    text = format_laser2d_lines(centers, scores, occluded)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)
    return path


def read_laser2d_results(path) -> Dict[str, np.ndarray]:
    """Read one frame's file; see :func:`parse_laser2d_lines`."""
    require_file(path)
    with open(path) as f:
        return parse_laser2d_lines(f.read(), path)
