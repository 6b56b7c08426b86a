"""Batched farthest point sampling: all samples iterate together on a padded [B, Nmax] layout."""
from __future__ import annotations

from typing import Optional, Union

import torch

from .batching import batch_or_zeros, group_by_batch


def farthest_point_sample(xyz: torch.Tensor, batch: Optional[torch.Tensor] = None,
                          num_samples: Union[int, torch.Tensor] = 1) -> torch.Tensor:
    """Indices of ``num_samples`` mutually far points per batch sample.

    Each sample starts at its first point (lowest row) and repeatedly adds the point farthest from
    those chosen. A sample with fewer points than requested repeats its first point once every
    point is taken (the PointNet++ CUDA behaviour), so the output length is exactly ``sum(S_b)``.

    Args:
        xyz: ``[N, 3]``; batch: int ``[N]`` sample ids (None: one sample).
        num_samples: int (same for every sample) or int64 ``[B]`` per-sample counts.
    Returns:
        int64 ``[S]`` rows of ``xyz``, grouped by sample in batch order, each in selection order.
    """
    if xyz.dim() != 2 or xyz.shape[1] != 3:
        raise ValueError(f"xyz must be [N, 3], got shape {tuple(xyz.shape)}")
    device = xyz.device
    n = xyz.shape[0]
    b_ids = batch_or_zeros(batch, n, device)
    if isinstance(num_samples, torch.Tensor):
        counts_req = num_samples.to(device=device, dtype=torch.long).reshape(-1)
        B = counts_req.numel()
        if n and int(b_ids.max()) >= B:
            raise ValueError(f"num_samples has {B} entries but batch ids go up to {int(b_ids.max())}")
    else:
        B = int(b_ids.max().item()) + 1 if n else 0
        counts_req = torch.full((B,), int(num_samples), dtype=torch.long, device=device)
    if (counts_req < 0).any():
        raise ValueError("num_samples must be >= 0")
    if B == 0 or int(counts_req.sum()) == 0:
        return torch.empty(0, dtype=torch.long, device=device)
    order, starts = group_by_batch(b_ids, B)
    sizes = torch.tensor([starts[i + 1] - starts[i] for i in range(B)], device=device)
    if ((sizes == 0) & (counts_req > 0)).any():
        raise ValueError("farthest_point_sample: a sample with no points was asked for samples")
    n_max = int(sizes.max())
    s_max = int(counts_req.max())
    # padded layout [B, n_max]: slot j of sample b holds row order[starts[b] + j]
    slot = torch.arange(n_max, device=device)
    real = slot[None, :] < sizes[:, None]
    start_t = torch.tensor(starts[:-1], device=device)
    rows = order[(start_t[:, None] + slot[None, :]).clamp_max(max(n - 1, 0))]
    # one contiguous [B, n_max] plane per axis: each step's distance is elementwise ops on contiguous
    # rows with the arithmetic of a sum over the last dim, so the same picks (that sum over a size-3
    # inner dim ran about 4x slower on CPU)
    planes = xyz[rows].float().permute(2, 0, 1).contiguous()       # [3, B, n_max]
    # padded slots start at -1: the minimum with any distance (>= 0) keeps them there, never picked
    min_d = torch.where(real, torch.full_like(planes[0], float("inf")), torch.full_like(planes[0], -1.0))
    cur = torch.zeros(B, dtype=torch.long, device=device)
    ar = torch.arange(B, device=device)
    d, term = torch.empty_like(min_d), torch.empty_like(min_d)
    picks = []
    for s in range(s_max):
        picks.append(cur)
        centre = planes[:, ar, cur, None]                             # [3, B, 1]
        torch.sub(planes[0], centre[0], out=d).mul_(d)
        for a in (1, 2):
            d.add_(torch.sub(planes[a], centre[a], out=term).mul_(term))
        torch.minimum(min_d, d, out=min_d)
        cur = torch.argmax(min_d, dim=1)
    chosen = torch.stack(picks, dim=1)                               # [B, s_max]
    picked = rows[ar[:, None], chosen]  # [B, s_max]
    keep = torch.arange(s_max, device=device)[None, :] < counts_req[:, None]
    return picked[keep]
