"""ScanNet detection mAP@0.25 / mAP@0.5: per-class VOC AP of axis-aligned 3D boxes.

The matching and AP are the project's :class:`BoxAP` (VOC rule, all-point AP) with the ScanNet
settings: the 18 benchmark classes, axis-aligned 3D IoU, thresholds 0.25 and 0.5.
"""
from __future__ import annotations

from typing import Sequence

from ..registry import METRICS
from .box_ap import BoxAP


@METRICS.register()
class ScanNetDetMetric(BoxAP):
    """``mAP_axis_aligned@0.25`` (primary), ``mAP_axis_aligned@0.5`` and ``AP_<class>@<thr>``."""

    def __init__(self, class_names: Sequence[str] = None, iou_thresholds: Sequence[float] = (0.25, 0.5)):
        from ..datasets.scannet_classes import DET_CLASSES

        super().__init__(class_names=class_names or DET_CLASSES, iou_thresholds=iou_thresholds,
                         iou_type="axis_aligned")
