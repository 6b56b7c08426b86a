"""ScanSubsample: keep every ``factor``-th beam of a 2D laser scan (a cheaper, coarser sensor)."""
from __future__ import annotations

from ...registry import TRANSFORMS


@TRANSFORMS.register()
class ScanSubsample:
    """``scans [T, P] -> [T, ceil(P / factor)]`` and ``scan_angles`` alike, starting at ``offset``."""

    def __init__(self, factor: int = 2, offset: int = 0):
        if factor < 1 or not 0 <= offset < factor:
            raise ValueError(f"ScanSubsample: need factor >= 1 and 0 <= offset < factor, got {factor}, {offset}")
        self.factor, self.offset = factor, offset

    def __call__(self, sample: dict) -> dict:
        sample["scans"] = sample["scans"][..., self.offset::self.factor]
        if "scan_angles" in sample:
            sample["scan_angles"] = sample["scan_angles"][self.offset::self.factor]
        return sample
