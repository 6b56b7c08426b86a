"""Ball query (PointNet++): the first k reference points within a radius, per batch sample.

A sample with many reference points looks only at the refs in the 27 grid cells (of edge >= the
radius) around each query: every ref inside the ball lies in one of them, so the answer is the
one the full distance matrix gives, at a cost that grows with the refs near each query rather
than with all of them.
"""
from __future__ import annotations

from typing import Optional

import torch

from .batching import batch_or_zeros, group_by_batch, num_batches
from .knn import CHUNK_ELEMENTS, _check_xyz, squared_distances, sum_of_squared_differences

#: A sample with more reference points than this searches the grid cells around each query
#: instead of all its refs.
GRID_MIN_REFS = 1024


def ball_query(query: torch.Tensor, ref: torch.Tensor, radius: float, k: int,
               query_batch: Optional[torch.Tensor] = None, ref_batch: Optional[torch.Tensor] = None) -> torch.Tensor:
    """int64 ``[M, k]``: the lowest-row ``ref`` points with ``|ref - query|^2 < radius^2`` (same batch).

    Follows the PointNet++ convention: rows are in increasing ref order, slots beyond the number
    found repeat the first one found, and a query with no ref inside the ball gets all -1.
    """
    _check_xyz(query, "query")
    _check_xyz(ref, "ref")
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    device = query.device
    M, N = query.shape[0], ref.shape[0]
    qb = batch_or_zeros(query_batch, M, device)
    rb = batch_or_zeros(ref_batch, N, device)
    out = torch.full((M, k), -1, dtype=torch.long, device=device)
    B = num_batches(qb, rb)
    q_order, q_starts = group_by_batch(qb, B)
    r_order, r_starts = group_by_batch(rb, B)
    ref = ref.to(query.dtype)
    for b in range(B):
        q_rows = q_order[q_starts[b]:q_starts[b + 1]]
        r_rows = r_order[r_starts[b]:r_starts[b + 1]]   # stable sort keeps ref rows increasing
        nr = r_rows.numel()
        if q_rows.numel() == 0 or nr == 0:
            continue
        kk = min(k, nr)
        r_xyz = ref[r_rows]
        first_inside = _grid_first_inside if nr > GRID_MIN_REFS and _grid_fits(r_xyz, radius) else _dense_first_inside
        for rows, first in first_inside(query, q_rows, r_xyz, radius, kk):
            found = first < nr
            sel = r_rows[first.clamp_max(nr - 1)]
            head = torch.where(found[:, :1], sel[:, :1], torch.full_like(sel[:, :1], -1))
            res = torch.where(found, sel, head)
            out[rows, :kk] = res
            if kk < k:
                out[rows, kk:] = head
    return out


def _dense_first_inside(query, q_rows, r_xyz, radius: float, kk: int):
    """Yield ``(rows, first)`` per chunk of ``q_rows``: ``first [len(rows), kk]`` holds the smallest
    positions in ``r_xyz`` inside each query's ball, ascending, ``len(r_xyz)`` where there are fewer."""
    nr = r_xyz.shape[0]
    rank = torch.arange(nr, device=r_xyz.device)
    step = max(1, CHUNK_ELEMENTS // max(1, 3 * nr))
    for s in range(0, q_rows.numel(), step):
        rows = q_rows[s:s + step]
        inside = squared_distances(query[rows], r_xyz) < float(radius) ** 2
        yield rows, _first_k(inside, rank, nr, kk)


def _first_k(inside: torch.Tensor, positions: torch.Tensor, nr: int, kk: int) -> torch.Tensor:
    """The ``kk`` smallest ``positions`` where ``inside`` per row, ascending, ``nr`` where fewer."""
    return torch.topk(torch.where(inside, positions, nr), kk, dim=1, largest=False, sorted=True).values


def _grid_fits(r_xyz: torch.Tensor, radius: float) -> bool:
    """Whether the refs span a grid of radius-wide cells with int64 keys (finite points, sane extent)."""
    if not (radius > 0 and bool(torch.isfinite(r_xyz).all())):
        return False                                   # NaN / inf refs are never inside: the dense path
    extent = ((r_xyz.max(0).values - r_xyz.min(0).values) / radius).tolist()
    cells = 1
    for e in extent:
        cells *= int(e) + 3
    return cells < 1 << 62


def _grid_first_inside(query, q_rows, r_xyz, radius: float, kk: int):
    """As :func:`_dense_first_inside`, testing only the refs in the 27 cells around each query."""
    device = r_xyz.device
    nr = r_xyz.shape[0]
    q_xyz = query[q_rows]
    r_planes = r_xyz.t().contiguous()                                   # [3, nr]: gathers read one plane
    # cells a little wider than the radius, so rounding cannot put a ref inside the ball two cells away
    cell = float(radius) * (1 + 1e-4) + 1e-12
    origin = r_xyz.min(0).values
    ref_cell = ((r_xyz - origin) / cell).floor().long() + 1           # >= 1: the -1 neighbour stays >= 0
    dims = ref_cell.max(0).values + 2
    key = (ref_cell[:, 0] * dims[1] + ref_cell[:, 1]) * dims[2] + ref_cell[:, 2]
    key_sorted, by_cell = torch.sort(key, stable=True)                 # within a cell: ascending position
    cell_keys, cell_size = torch.unique_consecutive(key_sorted, return_counts=True)
    cell_start = torch.cumsum(cell_size, 0) - cell_size
    # the 27 neighbour cells of every query: where their refs start in by_cell, and how many there are
    offsets = torch.stack(torch.meshgrid(*[torch.arange(-1, 2, device=device)] * 3, indexing="ij"), -1).view(-1, 3)
    nbr = ((q_xyz - origin) / cell).floor().long()[:, None, :] + 1 + offsets       # [m, 27, 3]
    in_grid = ((nbr >= 0) & (nbr < dims)).all(-1)
    nbr_key = (nbr[..., 0] * dims[1] + nbr[..., 1]) * dims[2] + nbr[..., 2]
    at = torch.searchsorted(cell_keys, nbr_key).clamp_max(cell_keys.numel() - 1)
    hit = in_grid & (cell_keys[at] == nbr_key)
    count = torch.where(hit, cell_size[at], 0)                                     # [m, 27]
    start = cell_start[at]
    ends = torch.cumsum(count, 1)
    # queries by candidate count, so that each chunk pads its candidates only to its own largest count
    by_count = torch.argsort(ends[:, -1])
    totals = ends[by_count, -1].tolist()
    s = 0
    while s < len(totals):
        e = min(len(totals), s + 512)
        e = min(e, s + max(1, CHUNK_ELEMENTS // (4 * max(kk, totals[e - 1]))))
        width = max(kk, totals[e - 1])
        pick = by_count[s:e]
        cnt, end, st = count[pick], ends[pick], start[pick]
        # candidate j of a query: the j-th ref over its neighbour cells in turn
        slot = torch.arange(width, device=device).expand(e - s, width).contiguous()
        seg = torch.searchsorted(end, slot, right=True)
        valid = seg < 27
        seg = seg.clamp_max(26)
        within = slot - (end.gather(1, seg) - cnt.gather(1, seg))
        cand = by_cell[(st.gather(1, seg) + within).clamp(0, nr - 1)]             # positions in r_xyz
        # the arithmetic of squared_distances, so the same inside test as the dense path
        q = q_xyz[pick]
        d = sum_of_squared_differences([q[:, None, a] for a in range(3)], [r_planes[a][cand] for a in range(3)])
        inside = valid & (d < float(radius) ** 2)
        yield q_rows[pick], _first_k(inside, cand, nr, kk)
        s = e
