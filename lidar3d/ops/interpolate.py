"""Feature propagation (PointNet++): inverse-distance weights over the three nearest known points."""
from __future__ import annotations

from typing import Optional

import torch

from .knn import knn


def three_nn_interpolate(unknown: torch.Tensor, known: torch.Tensor, known_feats: torch.Tensor,
                         unknown_batch: Optional[torch.Tensor] = None,
                         known_batch: Optional[torch.Tensor] = None, eps: float = 1e-8) -> torch.Tensor:
    """``[M, C]`` features at ``unknown [M, 3]`` from the 3 nearest ``known [N, 3]`` (same batch).

    Weights are ``1 / (distance + eps)`` normalised to sum to 1 (fewer than 3 known points in a
    sample: the available ones; none: zeros). Differentiable in ``known_feats``.
    """
    if known_feats.dim() != 2 or known_feats.shape[0] != known.shape[0]:
        raise ValueError(f"known_feats must be [{known.shape[0]}, C], got shape {tuple(known_feats.shape)}")
    idx, d2 = knn(unknown, known, 3, unknown_batch, known_batch)
    valid = idx >= 0
    w = torch.where(valid, 1.0 / (d2.clamp_min(0).sqrt() + eps), torch.zeros_like(d2))
    w = w / w.sum(1, keepdim=True).clamp_min(1e-30)
    gathered = known_feats[idx.clamp_min(0)]  # [M, 3, C]
    return (gathered * w.to(known_feats.dtype)[:, :, None]).sum(1)
