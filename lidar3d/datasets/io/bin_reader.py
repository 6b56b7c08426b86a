"""Raw float32 point files: KITTI ``velodyne/*.bin`` (x, y, z, r), nuScenes ``*.pcd.bin`` (5 floats)."""
from __future__ import annotations

import os

import numpy as np

from .errors import DataFormatError, check_finite_points, require_file


def read_points_bin(path, num_features: int = 4, dtype=np.float32, allow_empty: bool = False,
                    check_finite: bool = True) -> np.ndarray:
    """Read a headerless little-endian point file as ``[N, num_features]``.

    Raises :class:`DataFormatError` (naming ``path``) when the file is missing, its size is not a
    multiple of ``num_features * itemsize`` (a truncated download), it holds no point while
    ``allow_empty`` is False, or a coordinate is NaN/inf.
    """
    require_file(path)
    itemsize = np.dtype(dtype).itemsize
    size = os.path.getsize(path)
    record = num_features * itemsize
    if size % record:
        raise DataFormatError(path, f"size {size} B is not a multiple of {record} B "
                                    f"({num_features} x {np.dtype(dtype).name} per point): truncated file?")
    points = np.fromfile(path, dtype=np.dtype(dtype).newbyteorder("<")).astype(dtype, copy=False)
    points = points.reshape(-1, num_features)
    if points.shape[0] == 0 and not allow_empty:
        raise DataFormatError(path, "empty scan (0 points)")
    if check_finite:
        check_finite_points(points, path)
    return points


def write_points_bin(path, points: np.ndarray, dtype=np.float32) -> None:
    """Write ``[N, C]`` points as a headerless little-endian file (inverse of :func:`read_points_bin`)."""
    np.ascontiguousarray(points, dtype=np.dtype(dtype).newbyteorder("<")).tofile(path)
