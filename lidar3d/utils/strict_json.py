"""Strict JSON: every file the project writes parses with a strict parser (no NaN or Infinity).

A non-finite float, such as the AP of a class without ground truth (nothing to measure), is written
as ``null``; :func:`non_finite_keys` says where, so the caller can log why. numpy scalars and arrays
become plain numbers and lists.
"""
from __future__ import annotations

import json
import math
from typing import Any, List, Tuple

import numpy as np


def _clean(obj: Any, path: str, found: List[str]) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v, f"{path}.{k}" if path else str(k), found) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v, f"{path}[{i}]", found) for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist(), path, found)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        found.append(path)
        return None
    return obj


def to_strict(obj: Any) -> Tuple[Any, List[str]]:
    """``obj`` with every non-finite float replaced by None, and the dotted keys where that happened."""
    found: List[str] = []
    return _clean(obj, "", found), found


def non_finite_keys(obj: Any) -> List[str]:
    """Dotted keys of the non-finite floats in ``obj``."""
    return to_strict(obj)[1]


def dumps(obj: Any, **kwargs) -> str:
    """``json.dumps`` that writes non-finite floats as ``null`` and refuses anything else non-standard."""
    return json.dumps(to_strict(obj)[0], allow_nan=False, **kwargs)


def dump(obj: Any, fp, **kwargs) -> None:
    fp.write(dumps(obj, **kwargs))
