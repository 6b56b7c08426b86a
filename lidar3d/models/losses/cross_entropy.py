"""Cross entropy over per-voxel or per-point logits, with an ignore index and optional class weights."""
from __future__ import annotations

from typing import Optional, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ...registry import LOSSES


@LOSSES.register()
class CrossEntropyLoss(nn.Module):
    """Mean cross entropy of ``logits [N, K]`` against ``target int64 [N]``.

    Entries equal to ``ignore_index`` (default -1, the project's "unlabelled") do not count. When every
    entry is ignored (or ``N == 0``) the loss is a differentiable zero instead of PyTorch's NaN, so an
    unlabelled crop never poisons a training step. ``class_weight`` (length K) rescales each class.
    """

    def __init__(self, ignore_index: int = -1, class_weight: Optional[Sequence[float]] = None,
                 loss_weight: float = 1.0, label_smoothing: float = 0.0):
        super().__init__()
        self.ignore_index = int(ignore_index)
        self.loss_weight = float(loss_weight)
        self.label_smoothing = float(label_smoothing)
        weight = None if class_weight is None else torch.as_tensor(class_weight, dtype=torch.float32)
        self.register_buffer("class_weight", weight, persistent=False)

    def forward(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if logits.dim() != 2 or target.shape != logits.shape[:1]:
            raise ValueError(f"CrossEntropyLoss expects logits [N, K] and target [N], got "
                             f"{tuple(logits.shape)} and {tuple(target.shape)}")
        num_classes = logits.shape[1]
        if self.class_weight is not None and self.class_weight.numel() != num_classes:
            raise ValueError(f"CrossEntropyLoss: class_weight has {self.class_weight.numel()} entries "
                             f"but the logits have {num_classes} classes")
        target = target.long()
        valid = target != self.ignore_index
        bad = valid & ((target < 0) | (target >= num_classes))
        if bool(bad.any()):
            raise ValueError(f"CrossEntropyLoss: labels {target[bad].unique().tolist()} are outside "
                             f"[0, {num_classes}) and are not the ignore index {self.ignore_index}")
        if not bool(valid.any()):
            return logits.sum() * 0.0
        weight = None if self.class_weight is None else self.class_weight.to(logits.dtype)
        loss = F.cross_entropy(logits, target, weight=weight, ignore_index=self.ignore_index,
                               label_smoothing=self.label_smoothing)
        return loss * self.loss_weight
