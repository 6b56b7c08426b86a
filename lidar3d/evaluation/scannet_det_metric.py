"""ScanNet detection mAP@0.25 / mAP@0.5, as VoteNet's and 3DETR's AP calculator (``eval_det``) computes it.

Per class, detections of all scenes in decreasing score order; each takes its highest-IoU ground truth
(axis-aligned 3D IoU) and is a true positive when that IoU exceeds the threshold (strictly) and no
higher-scoring detection took it, else a false positive; AP is the VOC all-point area under the precision
envelope; the mean runs over the classes with ground truth (a class with ground truth but no detection
counts 0). This is :class:`BoxAP` with ``strict=True`` and the ScanNet settings: the 18 benchmark
classes, thresholds 0.25 and 0.5.
"""
from __future__ import annotations

from typing import Sequence

from ..registry import METRICS
from .box_ap import BoxAP
from ..datasets.scannet_classes import DET_CLASSES


@METRICS.register()
class ScanNetDetMetric(BoxAP):
    """``mAP_axis_aligned@0.25`` (primary), ``mAP_axis_aligned@0.5`` and ``AP_<class>@<thr>``."""

    def __init__(self, class_names: Sequence[str] = None, iou_thresholds: Sequence[float] = (0.25, 0.5)):
        super().__init__(class_names=class_names or DET_CLASSES, iou_thresholds=iou_thresholds,
                         iou_type="axis_aligned", strict=True)
