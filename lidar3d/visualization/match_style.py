"""Colours and legend shared by the prediction views: true positive green, false positive red, missed
ground truth orange, matched ground truth grey (dashed), predictions on an unlabelled frame blue."""
from __future__ import annotations

from typing import Dict, List

import numpy as np

TP, FP, MISSED, MATCHED_GT, UNLABELLED = "tab:green", "tab:red", "tab:orange", "0.45", "tab:blue"


def detection_colors(status: Dict[str, np.ndarray], has_gt: bool) -> List[str]:
    """One colour per detection of ``status`` (``tp [D]`` from the matching); blue without ground truth."""
    return [UNLABELLED if not has_gt else TP if t else FP for t in np.asarray(status["tp"], dtype=bool)]


def gt_colors(status: Dict[str, np.ndarray]) -> List[str]:
    """Grey for a matched ground-truth object, orange for a missed one."""
    return [MATCHED_GT if m else MISSED for m in np.asarray(status["gt_matched"], dtype=bool)]


def add_legend(ax, has_gt: bool, rule_text: str, score_thr: float, fontsize: float = 7, loc: str = "upper right"):
    """Legend naming the colours, the matching rule (e.g. ``BEV IoU > 0.7``) and the score threshold."""
    from matplotlib.lines import Line2D

    if has_gt:
        handles = [Line2D([], [], color=TP, lw=2, label=f"true positive ({rule_text})"),
                   Line2D([], [], color=FP, lw=2, label="false positive"),
                   Line2D([], [], color=MISSED, lw=2, label="missed ground truth"),
                   Line2D([], [], color=MATCHED_GT, lw=1.2, ls="--", label="matched ground truth")]
    else:
        handles = [Line2D([], [], color=UNLABELLED, lw=2, label="prediction (frame has no labels)")]
    handles.append(Line2D([], [], lw=0, label=f"score >= {score_thr:g}"))
    return ax.legend(handles=handles, fontsize=fontsize, loc=loc, framealpha=0.85)
