"""Softmax attention restricted to a neighbour list, with linear memory for backward.

This is the one compute kernel shared by Local, BigBird and every level of GHA. For each query ``i``
and its neighbour list ``idx[i]`` (``-1`` = no neighbour) it returns the *partial* softmax sums

    m_i = max_j s_ij,   D_i = sum_j exp(s_ij - m_i),   Y_i = sum_j exp(s_ij - m_i) v_j,
    s_ij = scale * q_i . k_j

so that results over several neighbourhoods (GHA levels, BigBird parts) can be merged exactly as in
online softmax (see ``partial_softmax.py``). ``m`` is a stabiliser, not a function value: the final
``Y / D`` does not depend on it, so it is returned as non-differentiable.

Why a custom autograd Function: the natural ``k[idx]`` gather is ``[N, K, H, E]`` -- 27x the size of
``k`` for a 3x3x3 window -- and plain autograd would keep it (and the ``[N, K, H]`` weights) alive for
backward. Here only ``q, k, v``, the neighbour table (and its transpose) and the ``[N, H]`` statistics
are saved; the gathers are recomputed chunk by chunk in backward, and queries are processed in chunks
so the transient gather stays below ``chunk_elements``. dK and dV are gathered through the transposed
table (``index_ops``) rather than scattered, which is several times faster on CPU and deterministic. Attention dropout draws its mask from a saved seed, so the mask is regenerated in
backward instead of stored.
"""
from __future__ import annotations

import contextlib
from typing import Optional, Tuple

import torch

from .index_ops import transpose_table

#: Upper bound on elements of one transient ``[chunk, K, H, E]`` gather, per device type. On CPU a
#: chunk of 2**21 (8 MiB of fp32) stays in cache between its gather and its products: one level of
#: 20k tokens x 27 neighbours x 4 heads x 16 channels took 440 ms forward + backward on one thread
#: against 895 ms with 2**24 chunks (2**20: 435 ms, 2**18: 487 ms). On CUDA, larger chunks mean
#: fewer launches.
CHUNK_ELEMENTS = {"cpu": 1 << 21, "cuda": 1 << 24}
#: ``chunk_elements=None``: the device's entry of ``CHUNK_ELEMENTS`` (2**24 on other devices).
DEFAULT_CHUNK_ELEMENTS = None


def _chunk_rows(n: int, k: int, h: int, e: int, budget: int) -> int:
    return max(1, min(n, budget // max(1, k * h * e)))


def _gather(x: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """Head-major gather: ``x [H, M, ...]``, ``rows [n, K]`` -> ``[H, n, K, ...]`` (one index_select)."""
    return x.index_select(1, rows.reshape(-1)).view((x.shape[0],) + tuple(rows.shape) + tuple(x.shape[2:]))


def _row_dot(x: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """``x [H, n, E]`` . ``rows [H, n, K, E]`` -> ``[H, n, K]``, as ``x[1, E] @ rows^T[E, K]`` batched: on
    CPU about 3x faster than ``rows[K, E] @ x[E, 1]`` (a batch of matrix-vector products)."""
    return torch.matmul(x.unsqueeze(-2), rows.transpose(-1, -2)).squeeze(-2)


def _no_autocast(device: torch.device):
    """Disable autocast inside the kernel (it manages dtypes itself); no-op on devices without autocast."""
    if device.type in ("cuda", "cpu"):
        return torch.autocast(device_type=device.type, enabled=False)
    return contextlib.nullcontext()


def _dropout_keep(shape, p: float, seed: int, chunk_id: int, device) -> torch.Tensor:
    """Bernoulli keep-mask of ``shape`` reproducible from ``(seed, chunk_id)``."""
    if torch.device(device).type == "meta":  # shape-only execution (memory accounting)
        return torch.empty(shape, dtype=torch.bool, device=device)
    gen = torch.Generator(device=device)
    gen.manual_seed((seed * 1000003 + chunk_id) % (1 << 63))
    return torch.rand(shape, generator=gen, device=device) >= p


def _head_major(x: torch.Tensor) -> torch.Tensor:
    return x.transpose(0, 1).contiguous()


class _NeighborhoodAttention(torch.autograd.Function):
    """Works head-major (``[H, N, E]``) inside, so every gathered ``[H, n, K, E]`` block is a batch of
    row-major matrices and each product is one ``matmul`` with no layout copy."""

    @staticmethod
    def forward(ctx, q, k, v, idx, idx_t, scale: float, dropout_p: float, seed: int, chunk_elements: int):
        n, h, e = q.shape
        kk = idx.shape[1]
        dv = v.shape[-1]
        rows = _chunk_rows(n, kk, h, max(e, dv), chunk_elements)
        acc = torch.promote_types(q.dtype, torch.float32)   # softmax statistics: fp32 (fp64 stays fp64)
        qh, kh, vh = _head_major(q), _head_major(k), _head_major(v)
        y = q.new_zeros((h, n, dv), dtype=acc)
        den = q.new_zeros((h, n), dtype=acc)
        mx = q.new_full((h, n), float("-inf"), dtype=acc)
        with _no_autocast(q.device):
            for ci, a in enumerate(range(0, n, rows)):
                b = min(n, a + rows)
                ids = idx[a:b]
                valid = ids >= 0                                                   # [n, K]
                safe = ids.clamp(min=0)
                s = _row_dot(qh[:, a:b], _gather(kh, safe))                         # [H, n, K]
                s = s.to(acc).mul_(scale).masked_fill_(~valid, float("-inf"))
                m = s.amax(dim=-1)                                                 # [H, n]
                m_safe = torch.where(torch.isfinite(m), m, torch.zeros_like(m))
                p = torch.exp(s - m_safe.unsqueeze(-1))                            # invalid -> 0
                den[:, a:b] = p.sum(dim=-1)
                mx[:, a:b] = m
                if dropout_p > 0:
                    keep = _dropout_keep(p.shape, dropout_p, seed, ci, q.device)
                    p = p * keep / (1.0 - dropout_p)
                y[:, a:b] = torch.matmul(p.to(v.dtype).unsqueeze(-2), _gather(vh, safe)).squeeze(-2)
        ctx.save_for_backward(qh, kh, vh, idx, idx_t, mx)
        ctx.cfg = (scale, dropout_p, seed, rows, chunk_elements, q.dtype, k.dtype, v.dtype)
        mx_out = mx.t()
        ctx.mark_non_differentiable(mx_out)
        return y.transpose(0, 1), den.t(), mx_out

    @staticmethod
    def backward(ctx, gy, gden, _gmx):
        qh, kh, vh, idx, idx_t, mx = ctx.saved_tensors
        scale, dropout_p, seed, rows, chunk_elements, q_dtype, k_dtype, v_dtype = ctx.cfg
        h, n, e = qh.shape
        kk = idx.shape[1]
        dv = vh.shape[-1]
        acc = mx.dtype
        dev = qh.device
        need_q, need_k, need_v = ctx.needs_input_grad[:3]
        gyh = _head_major(gy.to(acc)) if gy is not None else qh.new_zeros((h, n, dv), dtype=acc)
        gdh = gden.to(acc).t() if gden is not None else qh.new_zeros((h, n), dtype=acc)
        m_safe = torch.where(torch.isfinite(mx), mx, torch.zeros_like(mx))
        gq = torch.zeros((h, n, e), dtype=acc, device=dev) if need_q else None
        # pass 1, over query chunks: dq, and the per-edge weights that dk and dv need
        gs_all = torch.zeros((h, n, kk), dtype=acc, device=dev)   # dL/ds_ij (scaled)
        pd_all = torch.zeros((h, n, kk), dtype=acc, device=dev)   # dropped-out weights
        with _no_autocast(dev):
            for ci, a in enumerate(range(0, n, rows)):
                b = min(n, a + rows)
                ids = idx[a:b]
                valid = ids >= 0
                safe = ids.clamp(min=0)
                kg = _gather(kh, safe).to(acc)                                     # [H, n, K, E]
                s = _row_dot(qh[:, a:b].to(acc), kg).mul_(scale)
                s = s.masked_fill_(~valid, float("-inf"))
                p = torch.exp(s - m_safe[:, a:b].unsqueeze(-1))                    # [H, n, K]
                gpd = _row_dot(gyh[:, a:b], _gather(vh, safe).to(acc))
                if dropout_p > 0:
                    keep = _dropout_keep(p.shape, dropout_p, seed, ci, dev) / (1.0 - dropout_p)
                    pd_all[:, a:b] = p * keep
                    gp = gpd * keep + gdh[:, a:b].unsqueeze(-1)
                else:
                    pd_all[:, a:b] = p
                    gp = gpd + gdh[:, a:b].unsqueeze(-1)
                gs = p * gp * scale
                gs_all[:, a:b] = gs
                if need_q:
                    gq[:, a:b] = torch.matmul(gs.unsqueeze(-2), kg).squeeze(-2)
            # pass 2, over key chunks: dk_j = sum_i gs_ij q_i, dv_j = sum_i pd_ij gy_i, gathered through
            # the transposed neighbour table (flat edge ids i * K + slot)
            m_keys, kt = idx_t.shape
            gk = torch.zeros((h, m_keys, e), dtype=acc, device=dev) if need_k else None
            gv = torch.zeros((h, m_keys, dv), dtype=acc, device=dev) if need_v else None
            krows = _chunk_rows(m_keys, kt, h, max(e, dv), chunk_elements)
            gs_flat, pd_flat = gs_all.view(h, n * kk), pd_all.view(h, n * kk)
            for a in range(0, m_keys, krows):
                b = min(m_keys, a + krows)
                edges = idx_t[a:b]
                valid = edges >= 0
                safe = edges.clamp(min=0)
                src = torch.div(safe, kk, rounding_mode="floor")                   # query row of each edge
                if need_k:
                    w = _gather(gs_flat, safe).masked_fill_(~valid, 0.0)           # [H, n, Kt]
                    gk[:, a:b] = torch.matmul(w.unsqueeze(-2), _gather(qh, src).to(acc)).squeeze(-2)
                if need_v:
                    w = _gather(pd_flat, safe).masked_fill_(~valid, 0.0)
                    gv[:, a:b] = torch.matmul(w.unsqueeze(-2), _gather(gyh, src)).squeeze(-2)
        return (gq.transpose(0, 1).to(q_dtype) if need_q else None,
                gk.transpose(0, 1).to(k_dtype) if need_k else None,
                gv.transpose(0, 1).to(v_dtype) if need_v else None, None, None, None, None, None, None)


def neighborhood_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, idx: torch.Tensor,
                           scale: float, dropout_p: float = 0.0,
                           chunk_elements: Optional[int] = DEFAULT_CHUNK_ELEMENTS,
                           idx_t: Optional[torch.Tensor] = None,
                           ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Partial softmax attention of each query over its neighbour list.

    Args:
        q: ``[N, H, E]`` queries; k: ``[M, H, E]`` keys; v: ``[M, H, Dv]`` values (any float dtype).
        idx: Long ``[N, K]`` indices into ``k``/``v``, ``-1`` where a query has fewer neighbours.
        scale: logit scale (``1/sqrt(head_dim)``).
        dropout_p: attention-weight dropout (applied to the weights in ``Y`` only, so ``Y / D`` is the
            dropped-out softmax average, as in standard attention dropout).
        chunk_elements: bound on one transient gather (None: ``CHUNK_ELEMENTS`` of the device).
        idx_t: ``index_ops.transpose_table(idx, M)``; pass it when one neighbour table serves many calls
            (computed here otherwise). Backward gathers through it instead of scattering.
    Returns:
        ``(Y [N, H, Dv], D [N, H], m [N, H])`` in float32 (float64 for float64 inputs); ``m = -inf`` for
        a query with no neighbour.
    """
    if idx.dim() != 2 or idx.shape[0] != q.shape[0]:
        raise ValueError(f"idx must be [N={q.shape[0]}, K], got {tuple(idx.shape)}")
    if k.shape[:2] != v.shape[:2] or q.shape[1:] != k.shape[1:]:
        raise ValueError(f"shape mismatch: q {tuple(q.shape)}, k {tuple(k.shape)}, v {tuple(v.shape)}")
    if chunk_elements is None:
        chunk_elements = CHUNK_ELEMENTS.get(q.device.type, 1 << 24)
    seed = int(torch.randint(0, 1 << 62, (1,)).item()) if dropout_p > 0 else 0
    idx = idx.long()
    if idx_t is None:
        idx_t = transpose_table(idx, k.shape[0])
    return _NeighborhoodAttention.apply(q, k, v, idx, idx_t, float(scale), float(dropout_p), seed,
                                        int(chunk_elements))


def neighborhood_attention_reference(q, k, v, idx, scale: float) -> Tuple[torch.Tensor, ...]:
    """Plain-autograd version of :func:`neighborhood_attention` (no dropout), for tests."""
    valid = (idx >= 0).unsqueeze(-1)
    safe = idx.clamp(min=0)
    s = torch.einsum("nhe,nkhe->nkh", q, k[safe]) * scale
    s = s.masked_fill(~valid, float("-inf"))
    m = s.amax(dim=1).detach()
    m_safe = torch.where(torch.isfinite(m), m, torch.zeros_like(m))
    p = torch.exp(s - m_safe.unsqueeze(1))
    return torch.einsum("nkh,nkhd->nhd", p, v[safe]), p.sum(1), m
