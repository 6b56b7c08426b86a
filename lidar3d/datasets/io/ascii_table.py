"""Numbers from the token rows of an ASCII point file (PCD / PLY), with the file and line of a bad value."""
from __future__ import annotations

from typing import List, Sequence

import numpy as np

from .errors import DataFormatError


def ascii_table(rows: Sequence[List[str]], width: int, path, first_line: int) -> np.ndarray:
    """``rows`` of ``width`` tokens each -> float64 ``[len(rows), width]``; a wrong count or a non-numeric
    token is a :class:`DataFormatError` at its line (``first_line``: the file line of ``rows[0]``)."""
    for i, r in enumerate(rows):
        if len(r) != width:
            raise DataFormatError(path, f"expected {width} values, got {len(r)}", line=first_line + i)
    try:
        return np.array(rows, dtype=np.float64).reshape(-1, width)
    except ValueError:
        for i, r in enumerate(rows):
            for tok in r:
                try:
                    float(tok)
                except ValueError:
                    raise DataFormatError(path, f"non-numeric value {tok!r}", line=first_line + i) from None
        raise
