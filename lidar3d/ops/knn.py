"""Exact k-nearest neighbours within each batch sample, chunked so memory stays O(M * k)."""
from __future__ import annotations

from typing import Optional, Tuple

import torch

from .batching import batch_or_zeros, group_by_batch, num_batches

#: Upper bound on the query x reference distance block held at once (elements).
CHUNK_ELEMENTS = 1 << 22
#: ``backend="auto"`` uses scipy's cKDTree on CPU once a sample's query x reference count exceeds this.
KDTREE_MIN_PAIRS = 1 << 22


def _check_xyz(x: torch.Tensor, name: str) -> None:
    if x.dim() != 2 or x.shape[1] != 3:
        raise ValueError(f"{name} must be [N, 3], got shape {tuple(x.shape)}")


def squared_distances(query: torch.Tensor, ref: torch.Tensor) -> torch.Tensor:
    """``[M, N]`` squared Euclidean distances, from coordinate differences (no cancellation error).

    Summed axis by axis on ``[M, N]`` planes (see :func:`sum_of_squared_differences`); a ``[M, N, 3]``
    difference summed over its size-3 dim ran about 3x slower on CPU."""
    q, r = query.t(), ref.t()
    return sum_of_squared_differences([q[a][:, None] for a in range(3)], [r[a][None, :] for a in range(3)])


def sum_of_squared_differences(a, b) -> torch.Tensor:
    """``sum_i (a[i] - b[i])^2`` over the axes of two length-3 lists of broadcastable tensors, added
    x, then y, then z: the arithmetic of a sum over a last dim of 3, so every caller gets the same bits.
    In place unless autograd needs the intermediates."""
    if torch.is_grad_enabled() and any(t.requires_grad for t in (*a, *b)):
        return sum((x - y).square() for x, y in zip(a, b))
    d = torch.sub(a[0], b[0]).square_()
    term = torch.empty_like(d)
    for x, y in zip(a[1:], b[1:]):
        d.add_(torch.sub(x, y, out=term).square_())
    return d


def _kdtree_knn(q: torch.Tensor, r: torch.Tensor, k: int) -> torch.Tensor:
    """Row indices ``[M, k]`` of the k nearest ``r`` rows per ``q`` row, by scipy's cKDTree (CPU)."""
    from scipy.spatial import cKDTree
    _, ik = cKDTree(r.detach().double().numpy()).query(q.detach().double().numpy(), k=k)
    return torch.from_numpy(ik.reshape(q.shape[0], k)).long()


def knn(query: torch.Tensor, ref: torch.Tensor, k: int, query_batch: Optional[torch.Tensor] = None,
        ref_batch: Optional[torch.Tensor] = None, backend: str = "auto") -> Tuple[torch.Tensor, torch.Tensor]:
    """The ``k`` nearest ``ref`` points of every ``query`` point with the same batch id.

    Args:
        query: ``[M, 3]``; ref: ``[N, 3]``; query_batch ``[M]`` / ref_batch ``[N]`` int ids (None: one sample).
        backend: ``"torch"`` (chunked exact distances, any device), ``"kdtree"`` (scipy cKDTree, CPU
            tensors) or ``"auto"`` (cKDTree on CPU for samples with more than ``KDTREE_MIN_PAIRS``
            query x reference pairs, where it measured much faster). Both are exact; the distances
            are always recomputed in torch from the chosen indices, so they agree bit for bit.
    Returns:
        idx: int64 ``[M, k]`` rows of ``ref``, nearest first; -1 where the sample has fewer than k refs.
        dist2: ``[M, k]`` squared distances (``inf`` where idx is -1).
    """
    _check_xyz(query, "query")
    _check_xyz(ref, "ref")
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    if backend not in ("auto", "torch", "kdtree"):
        raise ValueError(f"knn backend must be 'auto', 'torch' or 'kdtree', got {backend!r}")
    device = query.device
    if backend == "kdtree" and device.type != "cpu":
        raise ValueError("knn backend 'kdtree' needs CPU tensors")
    M, N = query.shape[0], ref.shape[0]
    qb = batch_or_zeros(query_batch, M, device)
    rb = batch_or_zeros(ref_batch, N, device)
    idx = torch.full((M, k), -1, dtype=torch.long, device=device)
    dist2 = torch.full((M, k), float("inf"), dtype=query.dtype, device=device)
    B = num_batches(qb, rb)
    q_order, q_starts = group_by_batch(qb, B)
    r_order, r_starts = group_by_batch(rb, B)
    ref = ref.to(query.dtype)
    for b in range(B):
        q_rows = q_order[q_starts[b]:q_starts[b + 1]]
        r_rows = r_order[r_starts[b]:r_starts[b + 1]]
        nr = r_rows.numel()
        if q_rows.numel() == 0 or nr == 0:
            continue
        kk = min(k, nr)
        r_xyz = ref[r_rows]
        use_tree = backend == "kdtree" or (backend == "auto" and device.type == "cpu"
                                           and q_rows.numel() * nr > KDTREE_MIN_PAIRS and _has_scipy())
        if use_tree:
            ik = _kdtree_knn(query[q_rows], r_xyz, kk)
            idx[q_rows, :kk] = r_rows[ik]
            dist2[q_rows, :kk] = (query[q_rows][:, None, :] - r_xyz[ik]).pow(2).sum(-1)
            continue
        step = max(1, CHUNK_ELEMENTS // max(1, 3 * nr))
        for s in range(0, q_rows.numel(), step):
            rows = q_rows[s:s + step]
            d = squared_distances(query[rows], r_xyz)
            dk, ik = torch.topk(d, kk, dim=1, largest=False, sorted=True)
            idx[rows, :kk] = r_rows[ik]
            dist2[rows, :kk] = dk
    return idx, dist2


def _has_scipy() -> bool:
    try:
        import scipy.spatial  # noqa: F401
    except ImportError:
        return False
    return True
