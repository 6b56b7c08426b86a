"""The contract between an AttentionBlock and the attention mechanism it runs (Full, Local, BigBird, GHA).

A block builds the mechanism's topology once per forward and shares it by all its layers; each layer
hands the mechanism its per-head queries, keys and values. Anything that satisfies these two
protocols can be registered in ``ATTENTION`` and swapped in by one ``type`` in a config.
"""
from __future__ import annotations

from typing import List, Protocol, runtime_checkable

import torch


@runtime_checkable
class Topology(Protocol):
    """Who attends to whom, built from the tokens: neighbour tables, coarsening maps, sample groups.

    ``positions`` holds one ``[N_l, 3]`` metre tensor per level (one level for Full, Local, BigBird;
    the hierarchy's levels for GHA), for the positional codes; ``to(device)`` moves it.
    """

    positions: List[torch.Tensor]

    def to(self, device) -> "Topology": ...


@runtime_checkable
class AttentionMechanism(Protocol):
    """``build_topology(tokens)`` once per block, then per layer ``forward(q, k, v, topology, pos_embed,
    codes, dropout_p, layer)``: ``q, k, v [N, H, d]`` -> ``[N, H, d]`` in the input dtype.

    ``pos_embed.apply(q, k, codes[level])`` adds the positional terms of a level; ``layer`` lets a
    mechanism vary per layer (3DETR-m's masking radius in Full).
    """

    def build_topology(self, tokens) -> Topology: ...

    def forward(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, topology: Topology, pos_embed,
                codes: List, dropout_p: float = 0.0, layer: int = 0) -> torch.Tensor: ...
