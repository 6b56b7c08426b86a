"""The split update of thesis eq. 5.2: back-propagate l1 = l_reg + (1 - w) l_cls, free its graph, then
l2 = w l_mixup, and step once, so the plain and the mixed forward passes never hold memory together.

The gradient equals that of l1 + l2 (what the runner computes when a model returns both terms); this
function is the memory-saving form used by ``tools/finetune_online.py``.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

import torch


def _total(losses: Dict[str, torch.Tensor]) -> torch.Tensor:
    keys = [k for k in losses if k.startswith("loss")]
    if not keys:
        raise KeyError(f"model.loss returned no 'loss*' term (got {sorted(losses)})")
    return sum(losses[k] for k in keys)


def split_update_step(model, batch: Dict[str, Any], optimizer: torch.optim.Optimizer,
                      grad_clip: Optional[float] = None) -> Dict[str, float]:
    """One training iteration with eq. 5.2's split (plain update when the model has no mixup).

    ``model.loss(batch, terms=...)`` must accept 'main' and 'mixup' (``Laser2DDetector`` does).
    Returns the logged loss values as floats.
    """
    optimizer.zero_grad(set_to_none=True)
    main = model.loss(batch, terms="main")
    l1 = _total(main)
    l1.backward()
    logs = {k: float(v.detach()) for k, v in main.items()}
    del main, l1
    mix = getattr(model, "_mixup_cfg", lambda: None)()
    if mix is not None:
        l2 = model.loss(batch, terms="mixup")["loss_mixup"]
        l2.backward()
        logs["loss_mixup"] = float(l2.detach())
    if grad_clip:
        torch.nn.utils.clip_grad_norm_([p for p in model.parameters() if p.grad is not None], grad_clip)
    optimizer.step()
    logs["loss"] = sum(v for k, v in logs.items() if k.startswith("loss_"))
    return logs
