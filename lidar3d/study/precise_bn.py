"""Precise BatchNorm: replace a model's BN running statistics by their exact average over some training
frames. Short CPU schedules leave BN running stats far from the batch statistics when the momentum is
small (VoxelNet's 0.01), so an eval-mode model would score nothing; the study recalibrates before it
evaluates (training frames only, never the evaluation frames)."""
from __future__ import annotations

from typing import Iterable

import torch
from torch.nn.modules.batchnorm import _BatchNorm

from ..datasets.collate import collate, move_to


def precise_bn(model, samples: Iterable[dict], batch_size: int = 2, device=None) -> int:
    """Recompute BN running stats of ``model`` over ``samples`` (cumulative average); returns #BN layers."""
    layers = [m for m in model.modules() if isinstance(m, _BatchNorm)]
    if not layers:
        return 0
    for m in layers:
        m.reset_running_stats()
        m.momentum = None
    dev = device or next(model.parameters()).device
    model.train()
    samples = list(samples)
    with torch.no_grad():
        for i in range(0, len(samples), batch_size):
            model.predict(move_to(collate(samples[i:i + batch_size]), dev))
    model.eval()
    return len(layers)
