"""Point-GHA topology: kNN neighbourhoods, kNN-mean + farthest-point-sampling coarsening, NN interpolation.

Level 0 holds the input points with their ``k`` nearest neighbours (self included). To go from level h
to h+1 (eq. 7.7), farthest point sampling keeps ``ceil(n_b / sample_factor)`` tokens of each sample, and
each kept token becomes a coarse token that averages q, k, v and position over its level-h kNN
neighbourhood. A level-h token inherits the partial result of its nearest coarse token (eq. 7.8).

A sample stops once all its remaining tokens fit in one neighbourhood (``n_b <= k``): its local attention
at that level is then exact softmax over the sample. Sampling runs on tokens in a canonical order
(``canonical_order``) so that the hierarchy does not depend on the input row order.
"""
from __future__ import annotations

from typing import Optional

import torch

from lidar3d.ops.farthest_point_sample import farthest_point_sample
from lidar3d.ops.knn import knn

from .canonical_order import canonical_order
from .hierarchy import Hierarchy, Level


def build_point_hierarchy(pos: torch.Tensor, batch: torch.Tensor, k: int = 6, sample_factor: float = 2.0,
                          max_levels: Optional[int] = None) -> Hierarchy:
    """Levels of Point-GHA for point tokens ``pos [N, 3]`` (metres), ``batch [N]``.

    ``max_levels=1`` gives local (kNN) attention's single level.
    """
    if k < 1:
        raise ValueError(f"Point-GHA needs k >= 1 neighbours, got k={k}")
    if sample_factor <= 1:
        raise ValueError(f"sample_factor must be > 1 so that every level shrinks, got {sample_factor}")
    num_samples = int(batch.max().item()) + 1 if batch.numel() else 0
    pos = pos.detach()
    levels = []
    while True:
        nbr, _ = knn(pos, pos, k, batch, batch)
        level = Level(pos, batch, nbr)
        levels.append(level)
        if (max_levels is not None and len(levels) >= max_levels) or len(batch) == 0:
            break
        counts = torch.bincount(batch, minlength=num_samples)
        active_sample = counts > k
        if not bool(active_sample.any()):
            break
        act_rows = active_sample[batch].nonzero(as_tuple=True)[0]
        rows = act_rows[canonical_order(pos[act_rows], batch[act_rows])]
        keep = torch.ceil(counts.double() / sample_factor).long() * active_sample.long()
        centres = rows[farthest_point_sample(pos[rows], batch[rows], keep)]
        members = nbr[centres]                                            # [S, k] rows of level h
        valid = (members >= 0).unsqueeze(-1).to(pos.dtype)
        coarse_pos = (pos[members.clamp(min=0)] * valid).sum(1) / valid.sum(1).clamp(min=1)
        coarse_batch = batch[centres]
        nearest, _ = knn(pos[act_rows], coarse_pos, 1, batch[act_rows], coarse_batch)
        up = torch.full((len(batch),), -1, dtype=torch.long, device=batch.device)
        up[act_rows] = nearest[:, 0]
        level.up = up
        level.members = members
        pos, batch = coarse_pos, coarse_batch
    return Hierarchy(levels)
