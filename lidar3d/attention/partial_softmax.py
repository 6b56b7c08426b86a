"""Merging partial softmax sums (Y, D, m) with a running maximum, as in online softmax.

A partial result over some set of keys is ``m = max s``, ``D = sum exp(s - m)``,
``Y = sum exp(s - m) v``. Two partial results over disjoint (or, for GHA, deliberately overlapping)
key sets combine exactly into one with ``m = max(m1, m2)`` and both sums rescaled by ``exp(m_i - m)``;
the final attention output is ``Y / D``. Because every exponent is ``<= 0`` nothing overflows, and the
largest term of ``D`` is 1, so nothing underflows to ``0/0`` either -- logits of +-100 are fine in any
float dtype.
"""
from __future__ import annotations

from typing import Tuple

import torch

Partial = Tuple[torch.Tensor, torch.Tensor, torch.Tensor]


def _finite_or_zero(m: torch.Tensor) -> torch.Tensor:
    return torch.where(torch.isfinite(m), m, torch.zeros_like(m))


def merge_partials(a: Partial, b: Partial) -> Partial:
    """Combine partial sums ``a = (Y [N,H,Dv], D [N,H], m [N,H])`` and ``b`` of the same shapes."""
    ya, da, ma = a
    yb, db, mb = b
    m = torch.maximum(ma, mb)
    ms = _finite_or_zero(m)
    fa = torch.exp(ma - ms)          # ma = -inf -> 0
    fb = torch.exp(mb - ms)
    return ya * fa.unsqueeze(-1) + yb * fb.unsqueeze(-1), da * fa + db * fb, m


def normalize_partial(p: Partial) -> torch.Tensor:
    """Attention output ``Y / D`` ``[N, H, Dv]``; a query that saw no key (``D = 0``) gets zeros."""
    y, d, _ = p
    return y / d.clamp(min=torch.finfo(d.dtype).tiny).unsqueeze(-1)


def interpolate_partial(p: Partial, hierarchy, h: int) -> Partial:
    """The level-(h+1) partial result ``p`` inherited by the tokens of level ``h`` (GHA's interpolation,
    eq. 7.4/7.8: a token takes its parent's (Y, D, m); a token without parent gets an empty partial)."""
    y, d, m = p
    up = hierarchy.levels[h].up
    yg = hierarchy.interpolate(y, h)
    dg = hierarchy.interpolate(d, h)
    mg = torch.where((up >= 0).unsqueeze(-1), m.index_select(0, up.clamp(min=0)),
                     torch.full((), float("-inf"), dtype=m.dtype, device=m.device))
    return yg, dg, mg
