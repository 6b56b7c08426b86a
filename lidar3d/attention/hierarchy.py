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

It is built once per block forward (by ``VoxelHierarchy``/``PointHierarchy`` builders) and shared by
all layers of the block; only q, k and v change from layer to layer.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

import torch


@dataclass
class Level:
    pos: torch.Tensor
    batch: torch.Tensor
    neighbors: torch.Tensor
    up: Optional[torch.Tensor] = None
    members: Optional[torch.Tensor] = None
    counts: Optional[torch.Tensor] = field(default=None, repr=False)  # children per coarse token (voxel)
    up_rows: Optional[torch.Tensor] = field(default=None, repr=False)  # rows with up >= 0

    def __len__(self) -> int:
        return self.pos.shape[0]

    def to(self, device) -> "Level":
        return Level(*(None if t is None else t.to(device) for t in
                       (self.pos, self.batch, self.neighbors, self.up, self.members, self.counts, self.up_rows)))


class Hierarchy:
    """Levels 0..H-1 plus the coarsening operator that maps level-h features to level h+1."""

    def __init__(self, levels: List[Level]):
        if not levels:
            raise ValueError("a hierarchy needs at least one level")
        self.levels = levels

    def __len__(self) -> int:
        return len(self.levels)

    def __repr__(self) -> str:
        sizes = [len(l) for l in self.levels]
        return f"Hierarchy(levels={len(self.levels)}, tokens={sizes}, K={self.levels[0].neighbors.shape[1]})"

    @property
    def positions(self) -> List[torch.Tensor]:
        return [l.pos for l in self.levels]

    def to(self, device) -> "Hierarchy":
        """The same hierarchy on ``device`` (e.g. ``'meta'`` to account memory without computing)."""
        return Hierarchy([l.to(device) for l in self.levels])

    def truncated(self, num_levels: int) -> "Hierarchy":
        """The first ``num_levels`` levels (``1`` gives exactly local attention)."""
        levels = list(self.levels[:num_levels])
        last = levels[-1]
        levels[-1] = Level(last.pos, last.batch, last.neighbors)
        return Hierarchy(levels)

    def coarsen(self, x: torch.Tensor, h: int) -> torch.Tensor:
        """Features ``[N_h, ...]`` of level ``h`` averaged onto level ``h + 1`` ``[N_{h+1}, ...]``."""
        lvl, nxt = self.levels[h], self.levels[h + 1]
        if lvl.members is not None:
            valid = lvl.members >= 0
            w = valid.to(x.dtype) / valid.sum(1, keepdim=True).clamp(min=1).to(x.dtype)   # [N1, K']
            g = x[lvl.members.clamp(min=0)]                                              # [N1, K', ...]
            w = w.reshape(w.shape + (1,) * (x.dim() - 1))
            return (g * w).sum(1)
        rows = lvl.up_rows
        out = x.new_zeros((len(nxt),) + tuple(x.shape[1:])).index_add(0, lvl.up[rows], x[rows])
        cnt = lvl.counts.to(x.dtype).reshape((-1,) + (1,) * (x.dim() - 1))
        return out / cnt


def mean_by_index(x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """Mean of rows of ``x [N, C]`` grouped by ``index [N]`` (values in ``[0, size)``)."""
    out = x.new_zeros((size,) + tuple(x.shape[1:])).index_add(0, index, x)
    cnt = torch.bincount(index, minlength=size).clamp(min=1).to(x.dtype)
    return out / cnt.reshape((-1,) + (1,) * (x.dim() - 1))
