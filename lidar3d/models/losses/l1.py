"""Weighted L1 loss for box regression at positive locations."""
from __future__ import annotations

from typing import Optional, Sequence

import torch
from torch import nn

from ...registry import LOSSES


@LOSSES.register()
class L1Loss(nn.Module):
    """``sum(|pred - target| * weight) / avg_factor``.

    ``pred, target [..., D]``; ``weight`` broadcastable to them (e.g. a positive mask ``[..., 1]``);
    ``code_weights`` (length D) scale each regressed quantity; ``avg_factor`` defaults to the number of
    weighted entries along the leading dims (at least 1). Zero positives give a differentiable zero.
    """

    def __init__(self, loss_weight: float = 1.0, code_weights: Optional[Sequence[float]] = None):
        super().__init__()
        self.loss_weight = float(loss_weight)
        cw = None if code_weights is None else torch.as_tensor(code_weights, dtype=torch.float32)
        self.register_buffer("code_weights", cw, persistent=False)

    def forward(self, pred: torch.Tensor, target: torch.Tensor, weight: Optional[torch.Tensor] = None,
                avg_factor: Optional[float] = None) -> torch.Tensor:
        if pred.shape != target.shape:
            raise ValueError(f"L1Loss: pred {tuple(pred.shape)} and target {tuple(target.shape)} differ in shape")
        diff = (pred - target).abs()
        if self.code_weights is not None:
            if self.code_weights.numel() != pred.shape[-1]:
                raise ValueError(f"L1Loss: {self.code_weights.numel()} code_weights for {pred.shape[-1]} "
                                 f"regressed values")
            diff = diff * self.code_weights.to(diff)
        if weight is not None:
            diff = diff * weight
            if avg_factor is None:
                avg_factor = float(torch.broadcast_to(weight, pred.shape)[..., 0].gt(0).sum())
        elif avg_factor is None:
            avg_factor = float(pred[..., 0].numel())
        return diff.sum() / max(float(avg_factor), 1.0) * self.loss_weight
