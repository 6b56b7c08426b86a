"""Losses robust to noisy pseudo-labels (thesis 5.4.2): partially Huberized CE and mixup.

Both are registered in ``LOSSES`` so any 2D detector selects them by config, e.g.
``cls_loss=dict(type='PartiallyHuberizedBCE', tau=5.0)``.
"""
from __future__ import annotations

import math
from typing import Callable, Optional, Tuple

import torch
import torch.nn as nn
import torch.nn.functional as F

from ..registry import LOSSES
from ..registry import build


def partially_huberized_nll(p: torch.Tensor, tau: float = 5.0) -> torch.Tensor:
    """Eq. 5.1 on the probability ``p`` of the target class: -log p above 1/tau, linear below.

    The two pieces meet at p = 1/tau (both equal log tau) with equal slope -tau, so the loss and its
    gradient are continuous; the gradient magnitude is bounded by tau.
    """
    linear = -tau * p + math.log(tau) + 1.0
    return torch.where(p <= 1.0 / tau, linear, -torch.log(p.clamp(min=1.0 / tau)))


def partially_huberized_bce_with_logits(logits: torch.Tensor, target: torch.Tensor, tau: float = 5.0
                                        ) -> torch.Tensor:
    """Element-wise binary PHCE for logits and (soft) targets in [0, 1]: y·l(p) + (1-y)·l(1-p).

    ``log p`` is computed as ``logsigmoid`` for stability where the log branch applies.
    """
    target = target.to(logits.dtype)
    p = torch.sigmoid(logits)
    thr = 1.0 / tau
    c = math.log(tau) + 1.0
    pos = torch.where(p <= thr, -tau * p + c, -F.logsigmoid(logits))
    neg = torch.where(1 - p <= thr, -tau * (1 - p) + c, -F.logsigmoid(-logits))
    return target * pos + (1 - target) * neg


@LOSSES.register()
class PartiallyHuberizedBCE(nn.Module):
    """Binary partially Huberized cross-entropy (Menon et al. 2020; thesis eq. 5.1), tau = 5 by default.

    ``forward(logits [*], target [*], weight [*] or None)``; entries with target < 0 are ignored.
    Returns the mean over non-ignored entries (0 when there are none).
    """

    def __init__(self, tau: float = 5.0, loss_weight: float = 1.0):
        super().__init__()
        if tau <= 1:
            raise ValueError(f"PartiallyHuberizedBCE: tau must be > 1, got {tau}")
        self.tau = tau
        self.loss_weight = loss_weight

    def forward(self, logits: torch.Tensor, target: torch.Tensor, weight: Optional[torch.Tensor] = None
                ) -> torch.Tensor:
        valid = target >= 0
        loss = partially_huberized_bce_with_logits(logits, target.clamp(min=0), self.tau)
        w = valid.to(logits.dtype) if weight is None else weight * valid.to(logits.dtype)
        return self.loss_weight * (loss * w).sum() / w.sum().clamp(min=1.0)


def mixup(x: torch.Tensor, y: torch.Tensor, alpha: float = 0.2, lam: Optional[float] = None,
          generator: Optional[torch.Generator] = None) -> Tuple[torch.Tensor, torch.Tensor, float]:
    """Mix a batch with a permutation of itself: x̃ = λx_i + (1-λ)x_j, ỹ = λy_i + (1-λ)y_j.

    x [B, ...] inputs, y [B, ...] soft targets; λ ~ Beta(alpha, alpha) unless given. Returns (x̃, ỹ, λ).
    """
    if lam is None:
        lam = float(torch.distributions.Beta(alpha, alpha).sample())
    perm = torch.randperm(x.shape[0], generator=generator, device="cpu").to(x.device)
    return lam * x + (1 - lam) * x[perm], lam * y + (1 - lam) * y[perm], lam


@LOSSES.register()
class MixupClassification(nn.Module):
    """The mixup term of eq. 5.2 for a classification branch: ``w · l_cls(f(x̃), ỹ)``.

    ``forward(classify, inputs [B, ...], targets [B] in {0, 1, -1})`` mixes only labelled entries
    (targets ≥ 0); ``classify`` maps inputs to logits [B]. ``base_loss`` is a LOSSES config for soft
    targets (BCE with logits by default, or ``PartiallyHuberizedBCE``). With λ = 1 this is exactly
    ``w ·`` the plain loss. Detectors use it for the split update of eq. 5.2: backward
    ``l1 = l_reg + (1 - w) l_cls`` then ``l2 = w l_mixup`` separately, so the two graphs never coexist.
    """

    def __init__(self, weight: float = 0.7, alpha: float = 0.2, base_loss: Optional[dict] = None):
        super().__init__()
        self.weight = weight
        self.alpha = alpha
        self.base = build(base_loss, LOSSES) if base_loss else None

    def _loss(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if self.base is not None:
            return self.base(logits, target)
        return F.binary_cross_entropy_with_logits(logits, target.to(logits.dtype))

    def forward(self, classify: Callable[[torch.Tensor], torch.Tensor], inputs: torch.Tensor,
                targets: torch.Tensor, lam: Optional[float] = None) -> torch.Tensor:
        valid = targets >= 0
        if not bool(valid.any()):
            return inputs.new_zeros(())
        x, y = inputs[valid], targets[valid].to(inputs.dtype)
        xm, ym, _ = mixup(x, y, self.alpha, lam=lam)
        return self.weight * self._loss(classify(xm).reshape(ym.shape), ym)
