"""ScanNet v2 label spaces: the 20 segmentation and 18 detection benchmark classes as NYU40 ids."""
from __future__ import annotations

import numpy as np

SEG_CLASSES = ("wall", "floor", "cabinet", "bed", "chair", "sofa", "table", "door", "window", "bookshelf", "picture",
               "counter", "desk", "curtain", "refrigerator", "showercurtain", "toilet", "sink", "bathtub",
               "otherfurniture")
SEG_NYU40_IDS = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 24, 28, 33, 34, 36, 39)

DET_CLASSES = ("cabinet", "bed", "chair", "sofa", "table", "door", "window", "bookshelf", "picture", "counter",
               "desk", "curtain", "refrigerator", "showercurtain", "toilet", "sink", "bathtub", "garbagebin")
DET_NYU40_IDS = (3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 24, 28, 33, 34, 36, 39)


def nyu40_lookup(ids) -> np.ndarray:
    """Table ``[41]`` mapping a NYU40 id to its index in ``ids`` (-1 for ids outside the benchmark)."""
    table = np.full(41, -1, dtype=np.int64)
    table[list(ids)] = np.arange(len(ids))
    return table


def map_nyu40(labels: np.ndarray, ids) -> np.ndarray:
    """NYU40 ids ``[N]`` -> benchmark class indices ``[N]`` (-1 = ignored, also for ids > 40 or < 0)."""
    labels = np.asarray(labels, dtype=np.int64)
    table = nyu40_lookup(ids)
    valid = (labels >= 0) & (labels <= 40)
    return np.where(valid, table[np.clip(labels, 0, 40)], -1)


def benchmark_to_nyu40(indices, ids=SEG_NYU40_IDS) -> np.ndarray:
    """Benchmark class indices ``[N]`` -> their NYU40 ids ``[N]`` (the ids the ScanNet server expects).

    The inverse of :func:`map_nyu40` on the benchmark classes; an index outside ``[0, len(ids))``
    (an ignored label) has no NYU40 id and is an error.
    """
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    bad = (indices < 0) | (indices >= len(ids))
    if bad.any():
        raise ValueError(f"benchmark_to_nyu40: class index {int(indices[bad][0])} is outside [0, {len(ids)})")
    return np.asarray(ids, dtype=np.int64)[indices]
