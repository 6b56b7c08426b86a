"""The neighbourhood topology of GHA (and, with one level, of local attention).

A hierarchy is a list of levels. Level ``h`` holds ``N_h`` tokens with

    pos        float [N_h, 3]   metres (coarse tokens: mean position of what they cover)
    batch      Long  [N_h]      sample of each token
    neighbors  Long  [N_h, K]   neighbourhood T^(h) as row indices into level h, -1 = none
    up         Long  [N_h]      interpolation map (eq. 7.4/7.8): the level-(h+1) token whose partial
                                result token i inherits, -1 when its sample stopped at level h
    members    Long  [N_{h+1}, K'] or None: for point tokens, the level-h tokens a coarse token
                                averages (eq. 7.7); None for voxels, where a coarse token averages its
                                children, i.e. the tokens whose ``up`` points at it (2x2x2 average pool)

It is built once per block forward (by ``build_voxel_hierarchy``/``build_point_hierarchy``) and shared
by all layers of the block; only q, k and v change from layer to layer. The transposed tables that let
every backward be a gather (``index_ops``) are built here too, once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

import torch

from .index_ops import gather_mean, gather_rows, transpose_table


@dataclass
class Level:
    pos: torch.Tensor
    batch: torch.Tensor
    neighbors: torch.Tensor
    up: Optional[torch.Tensor] = None
    members: Optional[torch.Tensor] = None
    # derived tables (filled by Hierarchy): transposes for gather-only backward passes
    neighbors_t: Optional[torch.Tensor] = field(default=None, repr=False)
    up_t: Optional[torch.Tensor] = field(default=None, repr=False)          # children of each coarse token
    coarse_table: Optional[torch.Tensor] = field(default=None, repr=False)  # rows each coarse token averages
    coarse_table_t: Optional[torch.Tensor] = field(default=None, repr=False)

    def __len__(self) -> int:
        return self.pos.shape[0]

    def to(self, device) -> "Level":
        return Level(*(None if t is None else t.to(device) for t in
                       (self.pos, self.batch, self.neighbors, self.up, self.members, self.neighbors_t,
                        self.up_t, self.coarse_table, self.coarse_table_t)))


class Hierarchy:
    """Levels 0..H-1 plus the coarsening operator that maps level-h features to level h+1."""

    def __init__(self, levels: List[Level]):
        if not levels:
            raise ValueError("a hierarchy needs at least one level")
        self.levels = levels
        for h, lvl in enumerate(levels):
            if lvl.neighbors_t is None:
                lvl.neighbors_t = transpose_table(lvl.neighbors, len(lvl))
            if h + 1 < len(levels) and lvl.up is not None and lvl.up_t is None:
                n_next = len(levels[h + 1])
                lvl.up_t = transpose_table(lvl.up.unsqueeze(1), n_next)
                lvl.coarse_table = lvl.members if lvl.members is not None else lvl.up_t
                lvl.coarse_table_t = transpose_table(lvl.coarse_table, len(lvl))

    def __len__(self) -> int:
        return len(self.levels)

    def __repr__(self) -> str:
        sizes = [len(lvl) for lvl in self.levels]
        return f"Hierarchy(levels={len(self.levels)}, tokens={sizes}, K={self.levels[0].neighbors.shape[1]})"

    @property
    def positions(self) -> List[torch.Tensor]:
        return [lvl.pos for lvl in self.levels]

    def to(self, device) -> "Hierarchy":
        """The same hierarchy on ``device`` (e.g. ``'meta'`` to account memory without computing)."""
        return Hierarchy([lvl.to(device) for lvl in self.levels])

    def truncated(self, num_levels: int) -> "Hierarchy":
        """The first ``num_levels`` levels (``1`` gives exactly local attention)."""
        levels = list(self.levels[:num_levels])
        last = levels[-1]
        levels[-1] = Level(last.pos, last.batch, last.neighbors, neighbors_t=last.neighbors_t)
        return Hierarchy(levels)

    def coarsen(self, x: torch.Tensor, h: int) -> torch.Tensor:
        """Features ``[N_h, ...]`` of level ``h`` averaged onto level ``h + 1`` ``[N_{h+1}, ...]``."""
        lvl = self.levels[h]
        return gather_mean(x, lvl.coarse_table, lvl.coarse_table_t)

    def interpolate(self, x: torch.Tensor, h: int) -> torch.Tensor:
        """Rows of level ``h + 1`` inherited by the tokens of level ``h`` (zeros where ``up = -1``)."""
        lvl = self.levels[h]
        return gather_rows(x, lvl.up, lvl.up_t)


def mean_by_index(x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """Mean of rows of ``x [N, C]`` grouped by ``index [N]`` (values in ``[0, size)``); not differentiable
    cheaply -- used for positions while building a topology."""
    out = x.new_zeros((size,) + tuple(x.shape[1:])).index_add(0, index, x)
    cnt = torch.bincount(index, minlength=size).clamp(min=1).to(x.dtype)
    return out / cnt.reshape((-1,) + (1,) * (x.dim() - 1))
