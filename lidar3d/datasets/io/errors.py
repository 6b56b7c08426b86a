"""DataFormatError: a bad on-disk input, reported with the file (and line) that holds it."""
from __future__ import annotations

from typing import Optional
import os
import numpy as np
import logging


class DataFormatError(ValueError):
    """A dataset file is missing, truncated or malformed.

    The message always starts with ``path`` (and ``:line`` when the problem sits on one line), so the
    user can open the offending file directly instead of reading a traceback from inside numpy.
    """

    def __init__(self, path, message: str, line: Optional[int] = None):
        self.path = str(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


def require_file(path) -> None:
    """Raise :class:`DataFormatError` when ``path`` is not an existing file."""

    if not os.path.isfile(path):
        raise DataFormatError(path, "file not found")


def check_finite_points(points, path) -> None:
    """Raise when a point array has NaN/inf in any column (coordinates, reflectance, ...): names the
    first bad row (0-based) and column."""

    bad = ~np.isfinite(points)
    if bad.any():
        rows = bad.any(axis=1)
        first = int(np.flatnonzero(rows)[0])
        col = int(np.flatnonzero(bad[first])[0])
        what = ("x", "y", "z")[col] if col < 3 else f"column {col}"
        raise DataFormatError(path, f"{int(rows.sum())} point(s) with NaN/inf values (first at point {first}, {what})")


class SkipBadFrames:
    """Dataset mixin: with ``skip_bad=True`` a frame whose files raise :class:`DataFormatError` is logged
    and replaced by the next good one; by default the error propagates (a bad frame never silently
    becomes training data). Subclasses call ``self._load_or_skip(index)`` from ``__getitem__``.
    """

    skip_bad: bool = False

    def __getitem__(self, index: int):
        n = len(self)
        for step in range(n):
            i = (index + step) % n
            try:
                return super().__getitem__(i)
            except DataFormatError as err:
                if not self.skip_bad:
                    raise
                logging.getLogger("lidar3d.datasets").warning("skipping bad frame %d: %s", i, err)
        raise RuntimeError(f"{type(self).__name__}: every frame is bad")
