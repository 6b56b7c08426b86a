"""The collated ``batch['points']`` a point-cloud model reads, checked once with errors naming the model."""
from __future__ import annotations

from typing import Any, Dict, Optional

import torch


def require_finite_points(points: torch.Tensor, owner: str) -> torch.Tensor:
    """``points [N, 1 + C]`` unchanged; ValueError naming the count and first row of NaN/inf points."""
    if points.numel() and not bool(torch.isfinite(points).all()):
        bad = (~torch.isfinite(points).all(1)).nonzero()[:, 0]
        raise ValueError(f"{owner}: {bad.numel()} points have NaN/inf values (first at row {int(bad[0])})")
    return points


def batch_points(batch: Dict[str, Any], in_channels: Optional[int], owner: str) -> torch.Tensor:
    """``batch['points'] [N, 1 + in_channels]`` (batch index, x, y, z, ...), finite. KeyError when
    absent, ValueError for another shape (``in_channels=None`` accepts any column count)."""
    if "points" not in batch:
        raise KeyError(f"{owner}: the batch has no 'points'")
    pts = batch["points"]
    if not isinstance(pts, torch.Tensor) or pts.dim() != 2 or (
            in_channels is not None and pts.shape[1] != 1 + in_channels):
        shape = tuple(pts.shape) if isinstance(pts, torch.Tensor) else type(pts).__name__
        raise ValueError(f"{owner}: batch['points'] must be [N, 1 + in_channels = {1 + (in_channels or 3)}] "
                         f"(batch, x, y, z, ...), got {shape}")
    return require_finite_points(pts, owner)
