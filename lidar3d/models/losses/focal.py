"""Focal losses: the CenterNet penalty-reduced focal loss on Gaussian heatmaps, and sigmoid focal loss."""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ...registry import LOSSES


@LOSSES.register()
class GaussianFocalLoss(nn.Module):
    """CenterNet focal loss between predicted logits and a Gaussian target heatmap (same shape, e.g. ``[B, K, H, W]``).

    Peaks (target == 1) are positives with weight ``(1 - p)^alpha``; every other cell is a negative whose
    weight ``(1 - target)^gamma p^alpha`` fades near a peak. The sum is divided by the number of peaks
    (at least 1), so the loss does not grow with the map size.
    """

    def __init__(self, alpha: float = 2.0, gamma: float = 4.0, loss_weight: float = 1.0, eps: float = 1e-4):
        super().__init__()
        self.alpha, self.gamma, self.loss_weight, self.eps = float(alpha), float(gamma), float(loss_weight), eps

    def forward(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if logits.shape != target.shape:
            raise ValueError(f"GaussianFocalLoss: logits {tuple(logits.shape)} and target "
                             f"{tuple(target.shape)} differ in shape")
        pred = torch.sigmoid(logits.float()).clamp(self.eps, 1 - self.eps)
        target = target.float()
        pos = target.eq(1).float()
        neg_weight = (1 - target).pow(self.gamma)
        pos_loss = -torch.log(pred) * (1 - pred).pow(self.alpha) * pos
        neg_loss = -torch.log(1 - pred) * pred.pow(self.alpha) * neg_weight * (1 - pos)
        num_pos = pos.sum().clamp_min(1.0)
        return (pos_loss.sum() + neg_loss.sum()) / num_pos * self.loss_weight


@LOSSES.register()
class SigmoidFocalLoss(nn.Module):
    """RetinaNet sigmoid focal loss: ``logits [N, K]``, ``target int64 [N]`` in ``[0, K]`` (K = background).

    ``weight [N]`` (optional) scales entries, e.g. 0 for ignored anchors; the sum is divided by ``avg_factor``
    (default: the number of foreground entries, at least 1).
    """

    def __init__(self, alpha: float = 0.25, gamma: float = 2.0, loss_weight: float = 1.0):
        super().__init__()
        self.alpha, self.gamma, self.loss_weight = float(alpha), float(gamma), float(loss_weight)

    def forward(self, logits: torch.Tensor, target: torch.Tensor, weight=None, avg_factor=None) -> torch.Tensor:
        if logits.dim() != 2 or target.shape != logits.shape[:1]:
            raise ValueError(f"SigmoidFocalLoss expects logits [N, K] and target [N], got "
                             f"{tuple(logits.shape)} and {tuple(target.shape)}")
        k = logits.shape[1]
        onehot = F.one_hot(target.long().clamp(0, k), k + 1)[:, :k].to(logits.dtype)
        p = torch.sigmoid(logits)
        ce = F.binary_cross_entropy_with_logits(logits, onehot, reduction="none")
        p_t = p * onehot + (1 - p) * (1 - onehot)
        a_t = self.alpha * onehot + (1 - self.alpha) * (1 - onehot)
        loss = a_t * (1 - p_t).pow(self.gamma) * ce
        if weight is not None:
            loss = loss * weight[:, None]
        if avg_factor is None:
            avg_factor = (target < k).sum().clamp_min(1)
        return loss.sum() / avg_factor * self.loss_weight
