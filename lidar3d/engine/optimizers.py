"""Optimizers (OPTIMIZERS registry): torch's Adam, AdamW and SGD, built from a config.

``build_optimizer(dict(type='AdamW', lr=1e-3, weight_decay=0.01), model)``. Optional
``paramwise=dict(norm_decay_mult=0., bias_decay_mult=0.)`` puts norm weights and biases into a
parameter group with scaled weight decay (a common choice for detectors).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional

import torch
from torch import nn

from ..registry import OPTIMIZERS, build

OPTIMIZERS.register(name="Adam", obj=torch.optim.Adam)
OPTIMIZERS.register(name="AdamW", obj=torch.optim.AdamW)
OPTIMIZERS.register(name="SGD", obj=torch.optim.SGD)

_NORMS = (nn.modules.batchnorm._BatchNorm, nn.GroupNorm, nn.LayerNorm, nn.modules.instancenorm._InstanceNorm)


def _param_groups(model: nn.Module, weight_decay: float, paramwise: Dict[str, float]) -> List[Dict[str, Any]]:
    norm_mult = float(paramwise.get("norm_decay_mult", 1.0))
    bias_mult = float(paramwise.get("bias_decay_mult", 1.0))
    unknown = set(paramwise) - {"norm_decay_mult", "bias_decay_mult"}
    if unknown:
        raise KeyError(f"optimizer.paramwise: unknown key(s) {sorted(unknown)}; "
                       f"accepted: ['bias_decay_mult', 'norm_decay_mult']")
    plain, norm, bias = [], [], []
    for module in model.modules():
        for name, p in module.named_parameters(recurse=False):
            if not p.requires_grad:
                continue
            if isinstance(module, _NORMS):
                norm.append(p)
            elif name == "bias":
                bias.append(p)
            else:
                plain.append(p)
    groups = [dict(params=plain, weight_decay=weight_decay),
              dict(params=norm, weight_decay=weight_decay * norm_mult),
              dict(params=bias, weight_decay=weight_decay * bias_mult)]
    return [g for g in groups if g["params"]]


def build_optimizer(cfg: Optional[dict], model: nn.Module) -> torch.optim.Optimizer:
    """The optimizer ``cfg['type']`` over ``model``'s trainable parameters."""
    if cfg is None:
        raise KeyError("the config has no 'optimizer' (e.g. optimizer = dict(type='AdamW', lr=1e-3))")
    cfg = dict(cfg)
    paramwise = cfg.pop("paramwise", None)
    if paramwise:
        params: Any = _param_groups(model, float(cfg.get("weight_decay", 0.0)), dict(paramwise))
    else:
        params = [p for p in model.parameters() if p.requires_grad]
    if not params:
        raise ValueError("the model has no trainable parameters")
    return build(cfg, OPTIMIZERS, params=params)
