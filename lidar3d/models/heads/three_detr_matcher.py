"""Hungarian matching of 3DETR queries to ground-truth boxes (``scipy.optimize.linear_sum_assignment``).

Cost of query ``q`` for ground truth ``g`` (lower is better)::

    cost = w_cls * (-p_q[label_g]) + w_center * |c_q - c_g|_1 + w_giou * (-GIoU(box_q, box_g))

GIoU is the axis-aligned 3D GIoU (yaw ignored, as in 3DETR's matcher). The costs of all samples are
computed in one batched tensor pass; only the assignment itself runs per sample on the CPU.
"""
from __future__ import annotations

from typing import List, Sequence, Tuple

import numpy as np
import torch

from ...ops.boxes import axis_aligned_giou_3d


def hungarian_assign(cost: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Minimum-cost one-to-one assignment of rows (queries) to columns (targets): ``(rows, cols)``."""
    from scipy.optimize import linear_sum_assignment

    cost = np.asarray(cost, dtype=np.float64)
    if cost.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if not np.isfinite(cost).all():
        raise ValueError("hungarian_assign: the cost matrix has NaN or inf entries")
    rows, cols = linear_sum_assignment(cost)
    return rows.astype(np.int64), cols.astype(np.int64)


class HungarianMatcher:
    """Match per sample. ``__call__(probs [B, Q, K+1], boxes [B, Q, 6+], gt_boxes, gt_labels)`` returns a
    list of ``(query_idx, gt_idx)`` int64 tensor pairs, one per sample, on the input device."""

    def __init__(self, cost_class: float = 1.0, cost_center: float = 0.0, cost_giou: float = 2.0):
        self.cost_class, self.cost_center, self.cost_giou = float(cost_class), float(cost_center), float(cost_giou)

    @torch.no_grad()
    def __call__(self, probs: torch.Tensor, boxes: torch.Tensor, gt_boxes: Sequence[torch.Tensor],
                 gt_labels: Sequence[torch.Tensor]) -> List[Tuple[torch.Tensor, torch.Tensor]]:
        out = []
        for b, (gb, gl) in enumerate(zip(gt_boxes, gt_labels)):  # per sample: the assignment is sequential
            if gb.shape[0] == 0:
                empty = torch.zeros(0, dtype=torch.long, device=boxes.device)
                out.append((empty, empty))
                continue
            cost = -probs[b][:, gl] * self.cost_class  # [Q, G]
            if self.cost_center:
                cost = cost + self.cost_center * torch.cdist(boxes[b, :, :3], gb[:, :3], p=1)
            if self.cost_giou:
                cost = cost - self.cost_giou * axis_aligned_giou_3d(boxes[b, :, :6], gb[:, :6])
            rows, cols = hungarian_assign(cost.float().cpu().numpy())
            out.append((torch.from_numpy(rows).to(boxes.device), torch.from_numpy(cols).to(boxes.device)))
        return out
