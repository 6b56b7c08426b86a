"""Kernel maps: for every kernel offset, the (input row, output row) pairs a sparse conv connects.

Two builders, both vectorised over voxels (the only Python loops run over kernel offsets):

* :func:`build_submanifold_map` — output sites = input sites. Keys are sorted once; for each
  (dx, dy) column of the kernel one ``searchsorted`` finds where the z-run of neighbours starts and
  the whole run of ``kz`` offsets is read off the next sorted entries. Only half the columns are
  searched: ``j`` is the ``+o`` neighbour of ``i`` exactly when ``i`` is the ``-o`` neighbour of ``j``.
* :func:`build_strided_map` — output sites ``o`` with ``o * stride - padding + k * dilation`` an
  input site; the pairs come straight from enumerating each input's candidate outputs, no search.
"""
from __future__ import annotations

from typing import Sequence, Tuple

import torch

from .coords import IntOr3, coord_keys, keys_to_coords, offset_key, triple


class KernelMap:
    """Input/output row pairs of one sparse conv, grouped by kernel offset.

    Attributes:
        in_idx, out_idx: int64 ``[P]`` pairs, offset ``k`` owns ``[ptr[k], ptr[k + 1])``.
        ptr: list of ``K + 1`` ints.
        n_in, n_out: number of input and output sites.
        identity_offset: offset whose pairs are ``(i, i)`` for every site (submanifold centre);
            those pairs are not stored and the conv applies that weight with one dense matmul.
        table: int64 ``[n_out, K]`` input row per (output, offset), -1 where inactive (submanifold
            maps only; built lazily for strided maps by :meth:`out_table`).
    """

    def __init__(self, in_idx, out_idx, ptr, n_in, n_out, kernel_volume, identity_offset=None, table=None):
        self.in_idx = in_idx
        self.out_idx = out_idx
        self.ptr = list(ptr)
        self.n_in = int(n_in)
        self.n_out = int(n_out)
        self.kernel_volume = int(kernel_volume)
        self.identity_offset = identity_offset
        self.table = table
        self._groups = {}

    def __repr__(self) -> str:
        return (f"KernelMap(n_in={self.n_in}, n_out={self.n_out}, K={self.kernel_volume}, "
                f"pairs={len(self.in_idx) + (self.n_in if self.identity_offset is not None else 0)})")

    def pairs(self, k: int) -> Tuple[torch.Tensor, torch.Tensor]:
        """``(in_rows, out_rows)`` of offset ``k`` (identity offset: empty; handle separately)."""
        a, b = self.ptr[k], self.ptr[k + 1]
        return self.in_idx[a:b], self.out_idx[a:b]

    def reduce_groups(self, transposed: bool, budget_pairs: int):
        """Offset groups ``[(k0, k1, order, offsets)]`` of at most ~``budget_pairs`` pairs each.

        ``order`` lists the group's pair positions sorted by destination row (output row, or input
        row when ``transposed``) and ``offsets [n_dst]`` where each row's run starts, so that
        ``F.embedding_bag(order, buf, offsets, mode='sum')`` adds per-pair rows ``buf`` into their
        destination rows. Built once per (direction, budget) by a counting sort and cached.
        """
        key = (transposed, budget_pairs)
        if key not in self._groups:
            groups = []
            K = self.kernel_volume
            k0 = 0
            while k0 < K:
                k1 = k0 + 1
                while k1 < K and self.ptr[k1 + 1] - self.ptr[k0] <= budget_pairs:
                    k1 += 1
                if self.ptr[k1] > self.ptr[k0]:
                    groups.append((k0, k1) + self._counting_sort(k0, k1, transposed))
                k0 = k1
            self._groups[key] = groups
        return self._groups[key]

    def _counting_sort(self, k0: int, k1: int, transposed: bool):
        # Within one offset a destination row occurs at most once, so a pair's rank among the pairs
        # of its destination is the number of earlier offsets that also reach that destination.
        device = self.in_idx.device
        n_dst = self.n_in if transposed else self.n_out
        a, b = self.ptr[k0], self.ptr[k1]
        dst = (self.in_idx if transposed else self.out_idx)[a:b]
        counts = torch.tensor([self.ptr[k + 1] - self.ptr[k] for k in range(k0, k1)], device=device)
        k_local = torch.repeat_interleave(torch.arange(k1 - k0, device=device), counts)
        flat = k_local * n_dst + dst
        if self.table is not None and self.identity_offset is not None:
            # submanifold: the neighbour table already says which (offset, row) pairs exist; the
            # transposed direction of offset k is the table row of the mirrored offset K - 1 - k
            K = self.kernel_volume
            t = self.table.t()
            hits = (t[K - k1:K - k0].flip(0) if transposed else t[k0:k1]) >= 0
            if self.identity_offset in range(k0, k1):
                hits[self.identity_offset - k0] = False
        else:
            hits = torch.zeros((k1 - k0) * n_dst, dtype=torch.bool, device=device)
            hits[flat] = True
            hits = hits.view(k1 - k0, n_dst)
        rank = (torch.cumsum(hits, 0, dtype=torch.int32) - 1).view(-1)[flat]
        per_row = hits.sum(0)
        offsets = torch.cumsum(per_row, 0) - per_row
        order = torch.empty_like(dst)
        order[offsets[dst] + rank.long()] = torch.arange(b - a, device=device)
        return order, offsets

    def num_pairs(self) -> int:
        return int(self.in_idx.numel()) + (self.n_in if self.identity_offset is not None else 0)

    def out_table(self) -> torch.Tensor:
        """int64 ``[n_out, K]``: input row feeding each output at each offset, -1 where none."""
        if self.table is None:
            table = torch.full((self.n_out, self.kernel_volume), -1, dtype=torch.long, device=self.in_idx.device)
            ks = _offset_ids(self.ptr, self.in_idx.device)
            table[self.out_idx, ks] = self.in_idx
            if self.identity_offset is not None:
                table[:, self.identity_offset] = torch.arange(self.n_out, device=table.device)
            self.table = table
        return self.table


def _offset_ids(ptr: Sequence[int], device) -> torch.Tensor:
    counts = torch.tensor([ptr[k + 1] - ptr[k] for k in range(len(ptr) - 1)], device=device)
    return torch.repeat_interleave(torch.arange(len(ptr) - 1, device=device), counts)


def submanifold_table_t(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> torch.Tensor:
    """Neighbour table ``[K, N]`` of a centred odd kernel: ``T[k, i]`` = row of site ``coords[i] + offset_k``.

    Offsets are ordered (dx, dy, dz) lexicographically from -r to r (see ``kernel_offsets``), so
    row ``K // 2`` is the identity; -1 marks an inactive neighbour; only sites with the same batch
    index are neighbours. Keys are sorted once; each (dx, dy) column of the kernel costs one
    ``searchsorted`` for the start of its z-run, and the next z offsets are read by walking the
    sorted keys (the key of ``z + 1`` is the next entry when it exists). Only half the columns are
    searched: ``j`` is the ``+o`` neighbour of ``i`` exactly when ``i`` is the ``-o`` neighbour of ``j``.
    Every step is a dense tensor op over N (no boolean compaction).
    """
    ks = triple(kernel_size, "kernel_size")
    dil = triple(dilation, "dilation")
    if any(k % 2 == 0 or k < 1 for k in ks):
        raise ValueError(f"submanifold kernels need odd sizes, got {ks}")
    if any(d < 1 for d in dil):
        raise ValueError(f"dilation must be >= 1, got {dil}")
    device = coords.device
    n = coords.shape[0]
    kx, ky, kz = ks
    K = kx * ky * kz
    if n == 0:
        return torch.empty((K, 0), dtype=torch.long, device=device)
    keys = coord_keys(coords)
    sorted_keys, order = torch.sort(keys)
    # sentinels past the end let a walk step onto position n without a bounds check
    padded = torch.cat([sorted_keys, sorted_keys.new_full((1,), torch.iinfo(torch.int64).max)])
    rows = torch.arange(n, device=device)
    inverse = torch.empty_like(order)
    inverse[order] = rows                      # sorted position of each caller row
    rx, ry, rz = kx // 2, ky // 2, kz // 2
    dz = dil[2]
    table = torch.empty((K, n + 1), dtype=torch.long, device=device)  # column n: scatter dump
    table[:K // 2 + 1].fill_(-1)  # rows filled by the mirror scatter; the others are written whole
    order_pad = torch.cat([order, order.new_full((1,), -1)])
    centre_column = rx * ky + ry
    for ix in range(kx):
        for iy in range(ky):
            column = ix * ky + iy
            if column < centre_column:
                continue  # filled by symmetry below
            if column == centre_column:
                # own z-run: walk up from the site itself, z offsets 1 .. rz * dz
                first = keys
                pos = inverse + 1
                steps, base_j = range(1, rz * dz + 1), rz
            else:
                first = keys + offset_key((ix - rx) * dil[0], (iy - ry) * dil[1], -rz * dz)
                pos = torch.searchsorted(sorted_keys, first)
                steps, base_j = range(0, dz * (kz - 1) + 1), 0
            for m in steps:
                hit = padded[pos] == (first + m if m else first)
                if m % dz == 0:
                    row = table[column * kz + base_j + m // dz, :n]
                    torch.index_select(order_pad, 0, pos, out=row)
                    row.masked_fill_(~hit, -1)
                pos += hit
    # mirror: if j = T[k, i] for k > K // 2 then i = T[K - 1 - k, j]
    half = K // 2
    upper = table[half + 1:, :n]
    target = torch.where(upper >= 0, upper, n) + (torch.arange(half - 1, -1, -1, device=device) * (n + 1))[:, None]
    table[:half].view(-1).scatter_(0, target.reshape(-1), rows.expand(half, n).reshape(-1))
    table[half, :n] = rows
    return table[:, :n]


def submanifold_table(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> torch.Tensor:
    """``[N, K]`` neighbour table (a transposed view of :func:`submanifold_table_t`)."""
    return submanifold_table_t(coords, kernel_size, dilation).t()


def build_submanifold_map(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> KernelMap:
    """Kernel map of a submanifold conv (outputs = inputs); see :func:`submanifold_table_t`.

    Pairs are enumerated for the offsets after the centre only; the mirrored offset ``K - 1 - k``
    gets the same pairs with input and output swapped.
    """
    table_t = submanifold_table_t(coords, kernel_size, dilation)
    K, n = table_t.shape
    half = K // 2
    upper = table_t[half + 1:]
    valid = upper >= 0
    counts = valid.sum(1).tolist()
    rows = valid.nonzero(as_tuple=True)[1]
    src = upper.masked_select(valid)
    # offset half+1+u: out = rows, in = src ; mirrored offset half-1-u: out = src, in = rows
    starts = [0]
    for c in counts:
        starts.append(starts[-1] + c)
    in_parts, out_parts = [], []
    for k in range(K):
        if k < half:
            u = K - 1 - k - half - 1
            in_parts.append(rows[starts[u]:starts[u + 1]])
            out_parts.append(src[starts[u]:starts[u + 1]])
        elif k > half:
            u = k - half - 1
            in_parts.append(src[starts[u]:starts[u + 1]])
            out_parts.append(rows[starts[u]:starts[u + 1]])
    sizes = [counts[K - 1 - k - half - 1] if k < half else (0 if k == half else counts[k - half - 1])
             for k in range(K)]
    ptr = [0]
    for c in sizes:
        ptr.append(ptr[-1] + c)
    empty = torch.empty(0, dtype=torch.long, device=coords.device)
    in_idx = torch.cat(in_parts) if in_parts else empty
    out_idx = torch.cat(out_parts) if out_parts else empty
    return KernelMap(in_idx, out_idx, ptr, n, n, K, identity_offset=half, table=table_t.t())


def conv_output_shape(spatial_shape, kernel_size, stride, padding, dilation) -> Tuple[int, int, int]:
    """Dense output extent ``floor((D + 2p - d (k - 1) - 1) / s) + 1`` per axis (x, y, z)."""
    return tuple((d_ + 2 * p - dl * (k - 1) - 1) // s + 1
                 for d_, k, s, p, dl in zip(spatial_shape, kernel_size, stride, padding, dilation))


def build_strided_map(coords: torch.Tensor, kernel_size: IntOr3, stride: IntOr3, padding: IntOr3 = 0,
                      dilation: IntOr3 = 1, spatial_shape=None) -> Tuple[torch.Tensor, KernelMap]:
    """Output sites and kernel map of a (strided) sparse conv.

    Output site ``o`` (per axis) reads input ``o * stride - padding + k * dilation`` for kernel index
    ``k in [0, kernel_size)``, exactly like ``F.conv3d``. The output sites are every ``o >= 0`` (and
    ``o < `` the dense output extent when ``spatial_shape`` is given) that reads at least one active
    input. Offsets are numbered lexicographically over (kx, ky, kz) as in ``F.conv3d`` weights.

    Returns:
        out_coords: int32 ``[M, 4]`` sorted by (batch, x, y, z).
        kmap: :class:`KernelMap` from the input rows to the rows of ``out_coords``.
    """
    ks = triple(kernel_size, "kernel_size")
    st = triple(stride, "stride")
    pd = triple(padding, "padding")
    dl = triple(dilation, "dilation")
    if min(ks) < 1 or min(st) < 1 or min(dl) < 1 or min(pd) < 0:
        raise ValueError(f"bad conv geometry kernel_size={ks} stride={st} padding={pd} dilation={dl}")
    device = coords.device
    n = coords.shape[0]
    K = ks[0] * ks[1] * ks[2]
    limit = conv_output_shape(spatial_shape, ks, st, pd, dl) if spatial_shape is not None else None
    c = coords.long()
    outs, oks = [], []
    for axis in range(3):
        k = torch.arange(ks[axis], device=device)
        num = c[:, axis + 1, None] + pd[axis] - k[None, :] * dl[axis]   # [N, k_axis]
        ok = (num % st[axis] == 0) & (num >= 0)
        o = torch.div(num, st[axis], rounding_mode="floor")
        if limit is not None:
            ok &= o < limit[axis]
        outs.append(o)
        oks.append(ok)
    valid = oks[0][:, :, None, None] & oks[1][:, None, :, None] & oks[2][:, None, None, :]   # [N, kx, ky, kz]
    b = c[:, 0, None, None, None].expand(n, *ks)
    cand = torch.stack([b,
                        outs[0][:, :, None, None].expand(n, *ks),
                        outs[1][:, None, :, None].expand(n, *ks),
                        outs[2][:, None, None, :].expand(n, *ks)], -1).reshape(n, K, 4)
    valid = valid.reshape(n, K)
    vt = valid.t()                                   # [K, N], so nonzero groups pairs by offset
    k_ids, in_idx = vt.nonzero(as_tuple=True)
    keys = coord_keys(cand[in_idx, k_ids])
    out_keys, out_idx = torch.unique(keys, sorted=True, return_inverse=True)
    counts = vt.sum(1)
    ptr = [0] + torch.cumsum(counts, 0).tolist()
    kmap = KernelMap(in_idx, out_idx.reshape(-1), ptr, n, out_keys.numel(), K)
    return keys_to_coords(out_keys), kmap
