"""A token order that depends on the tokens, not on their row order.

Farthest point sampling starts at a sample's first row and BigBird draws random partners by row, so
both would make attention depend on how the rows happen to be ordered. Running them on the tokens
sorted by (batch, projection of the position on a fixed generic direction) makes the result
permutation equivariant: permuting the input rows permutes the output rows and nothing else.
"""
from __future__ import annotations

import torch

# A fixed direction with no simple rational ratios, so distinct positions almost never tie.
_DIRECTION = (0.5773502691896258, 0.6154797086703874, 0.5365729180004349)


def canonical_order(pos: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
    """Long ``[N]`` row order grouping tokens by batch, then by ``pos . u`` (float64)."""
    u = torch.tensor(_DIRECTION, dtype=torch.float64, device=pos.device)
    key = pos.detach().to(torch.float64) @ u
    order = torch.argsort(key, stable=True)
    return order[torch.argsort(batch[order], stable=True)]
