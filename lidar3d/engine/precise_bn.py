"""Precise BatchNorm: replace a model's BN running statistics by their exact average over training
batches. With a small momentum (VoxelNet's 0.01) and a short schedule the running statistics lag far
behind the weights, so the eval-mode model sees inputs normalised with stale statistics; recomputing
them on training data before evaluation removes that gap (no evaluation data is ever used)."""
from __future__ import annotations

from typing import Any, Callable, Dict, Iterable, Optional, Sequence

import torch
from torch.nn.modules.batchnorm import _BatchNorm

from ..datasets.collate import collate, move_to


def recompute_bn_stats(model: torch.nn.Module, batches: Iterable[Dict[str, Any]],
                       forward: Callable[[Dict[str, Any]], Any]) -> int:
    """Run ``forward(batch)`` in train mode without gradients over ``batches`` and set every BN layer's
    running mean / var to their cumulative average; momenta and the train/eval mode are restored.
    Returns the number of BN layers (0: nothing to do, ``batches`` is not consumed)."""
    layers = [m for m in model.modules() if isinstance(m, _BatchNorm)]
    if not layers:
        return 0
    momenta = [m.momentum for m in layers]
    was_training = model.training
    for m in layers:
        m.reset_running_stats()
        m.momentum = None                # cumulative moving average over the calls
    model.train()
    try:
        with torch.no_grad():
            for batch in batches:
                forward(batch)
    finally:
        for m, mom in zip(layers, momenta):
            m.momentum = mom
        model.train(was_training)
    return len(layers)


def precise_bn(model: torch.nn.Module, samples: Sequence[Dict[str, Any]], batch_size: int = 2,
               forward: Optional[Callable[[Dict[str, Any]], Any]] = None, device=None) -> int:
    """:func:`recompute_bn_stats` over ``samples`` collated into batches of ``batch_size`` on ``device``
    (default: the model's), through ``forward(batch)`` (default ``model.predict``); returns the number
    of BN layers. Used by :class:`~lidar3d.engine.hooks.PreciseBNHook` and the 2D-vs-3D study."""
    dev = device or next(model.parameters()).device
    forward = forward or model.predict
    batches = (move_to(collate(list(samples[i:i + batch_size])), dev) for i in range(0, len(samples), batch_size))
    return recompute_bn_stats(model, batches, forward)
