"""Kernel maps: for every kernel offset, the (input row, output row) pairs a sparse conv connects.

Two builders, both vectorised over voxels (the only Python loops run over kernel offsets):

* :func:`build_submanifold_map` — output sites = input sites, held as the int32 neighbour table
  ``[K, N + 1]`` (:class:`SubmanifoldMap`). Keys are sorted once (not at all when already sorted);
  for each (dx, dy) column of the kernel one search finds where the z-run of neighbours starts and
  the whole run of ``kz`` offsets is read off the next sorted entries. Only half the columns are
  searched: ``j`` is the ``+o`` neighbour of ``i`` exactly when ``i`` is the ``-o`` neighbour of ``j``.
* :func:`build_strided_map` — output sites ``o`` with ``o * stride - padding + k * dilation`` an
  input site; the pairs come straight from enumerating each input's candidate outputs, no search.
"""
from __future__ import annotations

from typing import Sequence, Tuple

import numpy as np
import torch

from .coords import IntOr3, coord_keys, keys_to_coords, offset_key, triple
from .row_order import ReorderedMap, sort_keys


#: Kernels with more offsets than this run tiled from their first call: a k5 stem's 125 small
#: GEMMs per chunk cost more than deriving the tiled layout (MinkUNet stem SubM k5 6 -> 32, a fresh
#: map, 2 CPU threads: 52 against 66 ms at 27k voxels, 181 against 228 ms at 125k), while a k3
#: map's first conv ran 6-16 % slower tiled (32 -> 32 channels).
EAGER_TILE_MIN_OFFSETS = 64


class KernelMap:
    """Input/output row pairs of one sparse conv, grouped by kernel offset.

    Attributes:
        in_idx, out_idx: int64 ``[P]`` pairs, offset ``k`` owns ``[ptr[k], ptr[k + 1])``.
        ptr: list of ``K + 1`` ints.
        n_in, n_out: number of input and output sites.
        identity_offset: offset whose pairs are ``(i, i)`` for every site (submanifold centre);
            those pairs are not stored and the conv applies that weight as a dense matmul per chunk.
    """

    identity_offset = None

    def __init__(self, in_idx, out_idx, ptr, n_in, n_out, kernel_volume, sorted_by: str = "out"):
        self.in_idx = in_idx
        self.out_idx = out_idx
        self.ptr = list(ptr)
        self.n_in = int(n_in)
        self.n_out = int(n_out)
        self.kernel_volume = int(kernel_volume)
        self.sorted_by = sorted_by  # which row index ascends within each offset's pairs
        self.table = None
        self._groups = {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_in={self.n_in}, n_out={self.n_out}, K={self.kernel_volume}, " \
               f"pairs={self.num_pairs()})"

    def pairs(self, k: int) -> Tuple[torch.Tensor, torch.Tensor]:
        """``(in_rows, out_rows)`` of offset ``k`` (identity offset: empty; handle separately)."""
        a, b = self.ptr[k], self.ptr[k + 1]
        return self.in_idx[a:b], self.out_idx[a:b]

    def directed_pairs(self, transposed: bool) -> Tuple[torch.Tensor, torch.Tensor, list]:
        """``(src, dst, ptr)`` pairs for data flowing input->output (or output->input when
        ``transposed``), grouped by offset with ``dst`` ascending within each offset."""
        key = ("pairs", transposed)
        if key not in self._groups:
            src, dst = (self.out_idx, self.in_idx) if transposed else (self.in_idx, self.out_idx)
            if self.sorted_by != ("in" if transposed else "out"):
                n_dst = self.n_in if transposed else self.n_out
                perm = torch.argsort(_offset_ids(self.ptr, dst.device) * n_dst + dst)
                src, dst = src[perm], dst[perm]
            self._groups[key] = (src, dst, list(self.ptr))
        return self._groups[key]

    def dst_chunks(self, transposed: bool, budget_pairs: int) -> "ChunkLayout":
        """The pairs of one direction laid out for the chunked conv (see :class:`ChunkLayout`).

        Destination rows are cut into chunks of at most ~``budget_pairs`` pairs; within a chunk the
        pairs are ordered by offset, then destination, so a chunk's source rows are one slice of
        the layout (one gather) and each offset's products one slice of the chunk buffer. A
        destination occurs at most once per offset, so the destination-sorted order that sums the
        products is a counting sort: the slot of pair ``(k, d)`` is the number of pairs with a
        smaller destination plus the number of earlier offsets reaching ``d`` (a running count over
        the validity mask). Built once per direction and budget, cached.
        """
        key = ("chunks", transposed, budget_pairs)
        if key in self._groups:
            return self._groups[key]
        src, dst, ptr = self.directed_pairs(transposed)
        device = dst.device
        K = self.kernel_volume
        n_dst = self.n_in if transposed else self.n_out
        P = dst.numel()
        if P == 0:
            layout = ChunkLayout(src, [(0, n_dst, 0, 0, [], None, None, None)] if n_dst else [], lambda: dst)
            self._groups[key] = layout
            return layout
        flat = _offset_ids(ptr, device) * n_dst + dst              # ascending: pairs are offset-major
        hits = torch.zeros(K * n_dst, dtype=torch.bool, device=device)
        hits[flat] = True
        hits = hits.view(K, n_dst)
        rank, row_start, _ = _destination_starts(hits, n_dst)
        edges = _chunk_edges(row_start, P, budget_pairs, n_dst)
        if len(edges) == 2:
            bounds = [[ptr[k], ptr[k + 1]] for k in range(K)]
        else:   # one search gives every (offset, edge) bound
            probes = (torch.arange(K, device=device) * n_dst)[:, None] + torch.tensor(edges, device=device)[None, :]
            bounds = torch.searchsorted(flat, probes).tolist()
        slot = row_start.index_select(0, dst)
        slot += rank.view(-1).index_select(0, flat)
        # chunk-major layout (chunk, offset, destination): the offset-major pieces [k][c] in (c, k) order
        C = len(edges) - 1
        sizes = [bounds[k][c + 1] - bounds[k][c] for k in range(K) for c in range(C)]
        chunk_major = [k * C + c for c in range(C) for k in range(K)]
        chunks, p0 = [], 0
        for c in range(C):
            segments = _segments(sizes[c::C])
            n_pairs = segments[-1][2] if segments else 0
            chunks.append([edges[c], edges[c + 1], p0, n_pairs, segments])
            p0 += n_pairs

        def reorder(t):
            if C == 1:
                return t
            pieces = t.split(sizes)
            return torch.cat([pieces[i] for i in chunk_major])

        order = torch.empty_like(slot).scatter_(0, reorder(slot), torch.arange(P, device=device))
        for chunk in chunks:
            r0, r1, p0, n_pairs = chunk[:4]
            local_order = order[p0:p0 + n_pairs]
            local_offsets = row_start[r0:r1]
            if p0:
                local_order -= p0
                local_offsets = local_offsets - p0
            chunk += [local_order, local_offsets, None]
        layout = ChunkLayout(reorder(src), [tuple(ch) for ch in chunks], lambda: reorder(dst))
        self._groups[key] = layout
        return layout

    def conv_layout(self, transposed: bool, budget_pairs: int, tile: int = None) -> "ChunkLayout":
        """The layout one conv call runs through: the first call through a map (its only call, in
        a fresh forward) gets the untiled :meth:`dst_chunks` layout, the cheapest to build, unless
        the kernel has more than ``EAGER_TILE_MIN_OFFSETS`` offsets; later calls get its
        ``tile``-row tiled copy (:meth:`ChunkLayout.tiled`, derived once), whose products are one
        batched GEMM per chunk."""
        reused = ("chunks", transposed, budget_pairs) in self._groups
        layout = self.dst_chunks(transposed, budget_pairs)
        if tile is None or not (reused or self.kernel_volume > EAGER_TILE_MIN_OFFSETS):
            return layout
        return self.tiled_layout(transposed, budget_pairs, tile)

    def tiled_layout(self, transposed: bool, budget_pairs: int, tile: int) -> "ChunkLayout":
        """The ``tile``-row tiled copy of :meth:`dst_chunks` (built once, cached)."""
        key = ("tiled", transposed, budget_pairs, tile)
        if key not in self._groups:
            self._groups[key] = self._build_tiled(transposed, budget_pairs, tile)
        return self._groups[key]

    def _build_tiled(self, transposed: bool, budget_pairs: int, tile: int) -> "ChunkLayout":
        return self.dst_chunks(transposed, budget_pairs).tiled(tile)

    def num_pairs(self) -> int:
        return int(self.in_idx.numel()) + (self.n_in if self.identity_offset is not None else 0)

    def out_table(self) -> torch.Tensor:
        """int64 ``[n_out, K]``: input row feeding each output at each offset, -1 where none."""
        if self.table is None:
            table = torch.full((self.n_out, self.kernel_volume), -1, dtype=torch.long, device=self.in_idx.device)
            table[self.out_idx, _offset_ids(self.ptr, self.in_idx.device)] = self.in_idx
            self.table = table
        return self.table


class SubmanifoldMap(KernelMap):
    """Kernel map of a submanifold conv (outputs = inputs), held as its neighbour table.

    ``padded_table`` int32 ``[K, N + 1]`` (int64 past 2^31 sites): entry ``[k, i]`` is the row of
    site ``i``'s neighbour at offset ``k`` (-1 where inactive); the last column is all -1, so flat
    indices ``k * (N + 1) + i`` address it directly. The conv reads the table through :meth:`dst_chunks`; the pair lists
    (``in_idx``, ``out_idx``, ``ptr``, offset-major with output rows ascending) are derived on first
    use. Offset ``k`` run backwards has the pairs of the mirror ``K - 1 - k`` run forwards, so one
    chunk layout serves both directions.
    """

    def __init__(self, padded_table: torch.Tensor, valid: torch.Tensor = None):
        K, width = padded_table.shape
        self.padded_table = padded_table
        self.n_in = self.n_out = width - 1
        self.kernel_volume = K
        self.identity_offset = K // 2
        self.sorted_by = "out"
        self.table = None
        self._groups = {}
        self._valid = valid
        self._pair_lists = None

    @property
    def valid(self) -> torch.Tensor:
        """bool ``[K, N + 1]``: where the table has a pair (the identity offset excluded)."""
        if self._valid is None:
            valid = self.padded_table >= 0
            valid[self.identity_offset] = False
            self._valid = valid
        return self._valid

    def _pairs_from_table(self):
        if self._pair_lists is None:
            width = self.n_in + 1
            flat = self.valid.view(-1).nonzero().squeeze(1)  # k * width + out_row: offset-major, out ascending
            in_idx = self.padded_table.view(-1).index_select(0, flat).long()
            out_idx = torch.fmod(flat, width)
            ptr = torch.searchsorted(flat, torch.arange(self.kernel_volume + 1, device=flat.device) * width)
            self._pair_lists = (in_idx, out_idx, ptr.tolist())
        return self._pair_lists

    in_idx = property(lambda self: self._pairs_from_table()[0])
    out_idx = property(lambda self: self._pairs_from_table()[1])
    ptr = property(lambda self: self._pairs_from_table()[2])

    def num_pairs(self) -> int:
        return int(self.valid.sum()) + self.n_in

    def out_table(self) -> torch.Tensor:
        if self.table is None:
            self.table = self.padded_table[:, :self.n_in].t().long()
        return self.table

    def dst_chunks(self, transposed: bool, budget_pairs: int) -> "ChunkLayout":
        """:meth:`KernelMap.dst_chunks` read off the table; the transposed layout is the forward one
        with offset ``k`` relabelled ``K - 1 - k`` (same rows, same order, no extra work)."""
        key = ("chunks", transposed, budget_pairs)
        if key not in self._groups:
            if transposed:
                K = self.kernel_volume
                self._groups[key] = self.dst_chunks(False, budget_pairs).mirrored(K)
            else:
                self._groups[key] = _table_layout(self.padded_table, self.valid, budget_pairs)
        return self._groups[key]

    def _build_tiled(self, transposed: bool, budget_pairs: int, tile: int) -> "ChunkLayout":
        """The transposed tiled copy is the forward one mirrored (tiling moves segments by position
        only), so a training step tiles a map once."""
        if transposed:
            return self.tiled_layout(False, budget_pairs, tile).mirrored(self.kernel_volume)
        return super()._build_tiled(False, budget_pairs, tile)


class ChunkLayout:
    """The pairs of one kernel map and direction, ordered for the chunked conv.

    Attributes:
        src: int ``[Q]`` source row of every layout row, chunk-major (chunk, offset, destination).
        dst: int64 ``[Q]`` destination row of every layout row (built on first use).
        tile: ``None``, or the rows per tile of a tiled layout (:meth:`tiled`).
        pads: tiled layouts only: per chunk, the int64 rows (relative to ``p0``) that are padding.
        chunks: the chunks in destination order, covering every destination row; each is
            ``(r0, r1, p0, rows, segments, order, offsets, tile_k)``: layout rows
            ``[p0, p0 + rows)`` feed destination rows ``r0..r1``; ``segments`` lists ``(k, s, e)``,
            the chunk's pairs ``[s, e)`` (relative to ``p0``) of offset ``k``;
            ``F.embedding_bag(order, products, offsets, mode='sum')`` sums the chunk's products
            into its destination rows (a chunk with ``rows == 0`` has no products to sum); and
            ``tile_k`` (tiled layouts only) is the int64 offset of each tile.
    """

    def __init__(self, src, chunks, make_dst, tile=None, pads=None):
        self.src = src
        self.chunks = chunks
        self.tile = tile
        self.pads = pads
        self._dst = None
        self._make_dst = make_dst

    @property
    def dst(self) -> torch.Tensor:
        if self._dst is None:
            self._dst = self._make_dst()
        return self._dst

    def mirrored(self, kernel_volume: int) -> "ChunkLayout":
        """The same layout with offset ``k`` read as ``kernel_volume - 1 - k`` (tensors shared)."""
        last = kernel_volume - 1
        chunks = [(r0, r1, p0, n, [(last - k, s, e) for k, s, e in segments], order, offsets,
                   None if tile_k is None else last - tile_k)
                  for r0, r1, p0, n, segments, order, offsets, tile_k in self.chunks]
        return ChunkLayout(self.src, chunks, lambda: self.dst, self.tile, self.pads)

    def tiled(self, tile: int) -> "ChunkLayout":
        """This layout with every offset's segment moved to start on a multiple of ``tile`` rows of
        its chunk. The rows in between are padding (source row 0, never summed), so a chunk's
        products are one ``bmm`` over ``[rows / tile, tile, C]`` with each tile's weight. Built with
        a few ops over all pairs at once (the Python loop only does list arithmetic)."""
        device = self.src.device
        shift, sizes, tile_ks, tile_counts, chunks, q0 = [], [], [], [], [], 0
        for r0, r1, p0, n, segments, order, offsets, _ in self.chunks:
            moved, start = [], 0
            for k, s, e in segments:
                tiles = -(-(e - s) // tile)
                moved.append((k, start, start + e - s))
                shift.append(q0 + start - p0 - s)       # layout position p0 + i -> q0 + start + (i - s)
                sizes.append(e - s)
                tile_ks.append(k)
                tile_counts.append(tiles)
                start += tiles * tile
            chunks.append([r0, r1, q0, start, moved, order, offsets])
            q0 += start
        n_pairs = sum(sizes)

        def moved_rows():                                       # new position of every pair
            moved = torch.repeat_interleave(torch.tensor(shift, dtype=torch.long, device=device),
                                            torch.tensor(sizes, dtype=torch.long, device=device), output_size=n_pairs)
            return moved.add_(torch.arange(n_pairs, device=device))
        row = moved_rows()
        src = self.src.new_zeros(q0).scatter_(0, row, self.src[:n_pairs])
        tile_k = torch.repeat_interleave(torch.tensor(tile_ks, dtype=torch.long, device=device),
                                         torch.tensor(tile_counts, dtype=torch.long, device=device),
                                         output_size=q0 // tile)
        padding = torch.ones(q0, dtype=torch.bool, device=device).index_fill_(0, row, False).nonzero().squeeze(1)
        pad_ends = torch.searchsorted(padding, torch.tensor([c[2] + c[3] for c in chunks], device=device)).tolist()
        pads, done = [], 0
        for chunk, (r0, r1, p0, n, *_), end in zip(chunks, self.chunks, pad_ends):
            c0, rows, order = chunk[2], chunk[3], chunk[5]
            pads.append(padding[done:end] - c0)
            done = end
            if rows:
                chunk[5] = row[p0:p0 + n].index_select(0, order).sub_(c0).to(order.dtype)
                chunk.append(tile_k[c0 // tile:(c0 + rows) // tile])
            else:
                chunk.append(None)

        def make_dst():
            return torch.zeros(q0, dtype=torch.long, device=device).scatter_(0, moved_rows(), self.dst[:n_pairs])
        return ChunkLayout(src, [tuple(c) for c in chunks], make_dst, tile, pads)


def _table_layout(table: torch.Tensor, valid: torch.Tensor, budget_pairs: int) -> ChunkLayout:
    """The forward :class:`ChunkLayout` of a submanifold map from its padded table ``[K, N + 1]``
    and validity mask: per chunk of output rows, one ``nonzero`` of the mask's columns lists the
    pairs offset-major (the chunk-major layout directly), the table gives their sources, and the
    counting-sort slots give the embedding-bag order."""
    K, width = table.shape
    n = width - 1
    device = table.device
    empty, no_dst = table.new_empty(0), torch.empty(0, dtype=torch.long, device=device)
    if n == 0:
        return ChunkLayout(empty, [], lambda: no_dst)
    rank, row_start, P = _destination_starts(valid, n)
    if P == 0:
        return ChunkLayout(empty, [(0, n, 0, 0, [], None, None, None)], lambda: no_dst)
    edges = _chunk_edges(row_start, P, budget_pairs, n)
    starts = torch.cat([row_start, row_start.new_full((1,), P)])[edges].tolist()
    src = torch.empty(P, dtype=table.dtype, device=device)
    slot = torch.empty(P, dtype=torch.long, device=device)   # destination-sorted position of each pair
    flat_table, flat_rank = table.view(-1), rank.view(-1)
    bounds, segment_sizes = list(zip(edges[:-1], edges[1:], starts[:-1], starts[1:])), []
    for r0, r1, p0, p1 in bounds:
        k_idx, d_idx = valid[:, r0:r1].nonzero().unbind(1)         # offset-major, destinations ascending
        d_idx = d_idx.contiguous()
        flat = torch.add(d_idx, k_idx, alpha=width)               # table position, counted from column r0
        torch.index_select(flat_table[r0:], 0, flat, out=src[p0:p1])
        torch.index_select(row_start[r0:r1], 0, d_idx, out=slot[p0:p1]).add_(flat_rank[r0:].index_select(0, flat))
        segment_sizes.append(valid[:, r0:r1].view(torch.uint8).sum(1, dtype=torch.int32))
    # chunks are contiguous in both orders, so one scatter inverts all of them; order and offsets
    # are int32, half the memory of int64 (the embedding bag takes either, both alike)
    order = torch.empty(P, dtype=torch.int32, device=device).scatter_(
        0, slot, torch.arange(P, dtype=torch.int32, device=device))
    layout_chunks = []
    for (r0, r1, p0, p1), sizes in zip(bounds, torch.stack(segment_sizes).tolist()):
        local_order, offsets = order[p0:p1], (row_start[r0:r1] - p0).to(torch.int32)
        if p0:
            local_order -= p0
        layout_chunks.append((r0, r1, p0, p1 - p0, _segments(sizes), local_order, offsets, None))

    def make_dst():
        dst = torch.empty(P, dtype=torch.long, device=device)
        for r0, r1, p0, m, *_ in layout_chunks:
            torch.add(valid[:, r0:r1].nonzero(as_tuple=True)[1], r0, out=dst[p0:p0 + m])
        return dst
    return ChunkLayout(src, layout_chunks, make_dst)


def _destination_starts(hits: torch.Tensor, n: int):
    """``(rank, row_start, P)`` of a pair mask ``hits`` bool ``[K, >= n]`` (offset, destination):
    ``rank`` from :func:`_exclusive_count`, ``row_start`` int64 ``[n]`` the number of pairs with a
    smaller destination, ``P`` the number of pairs."""
    K = hits.shape[0]
    rank = _exclusive_count(hits)
    per_row = (rank[K - 1, :n] + hits[K - 1, :n]).long()
    row_end = torch.cumsum(per_row, 0)
    return rank, row_end - per_row, int(row_end[-1])


def _chunk_edges(row_start: torch.Tensor, P: int, budget_pairs: int, n: int) -> list:
    """Destination-row edges ``[0, ..., n]`` of chunks of at most ~``budget_pairs`` pairs."""
    n_chunks = -(-P // budget_pairs)
    if n_chunks <= 1:
        return [0, n]
    cuts = torch.searchsorted(row_start, torch.arange(1, n_chunks, device=row_start.device) * budget_pairs)
    return torch.unique(torch.cat([cuts.new_zeros(1), cuts, cuts.new_full((1,), n)])).tolist()


def _segments(sizes) -> list:
    """``(k, s, e)`` of the non-empty offsets when offset ``k`` has ``sizes[k]`` consecutive pairs."""
    segments, start = [], 0
    for k, size in enumerate(sizes):
        if size:
            segments.append((k, start, start + size))
            start += size
    return segments


def _exclusive_count(hits: torch.Tensor) -> torch.Tensor:
    """``R[k, d]`` = number of ``k' < k`` with ``hits[k', d]`` for a bool ``[K, D]`` (small ints).

    One in-place add per offset in uint8 (no dtype conversion); on CPU about 10x faster than
    ``torch.cumsum`` along dim 0.
    """
    K = hits.shape[0]
    dtype = torch.uint8 if K < 256 else torch.int32   # K - 1 + 1 must fit (callers add the last row)
    steps = hits.view(torch.uint8) if dtype == torch.uint8 else hits
    rank = torch.empty(hits.shape, dtype=dtype, device=hits.device)
    rows, step_rows = rank.unbind(0), steps.unbind(0)
    rows[0].zero_()
    for k in range(1, K):
        torch.add(rows[k - 1], step_rows[k - 1], out=rows[k])
    return rank


def _offset_ids(ptr: Sequence[int], device) -> torch.Tensor:
    counts = torch.tensor([ptr[k + 1] - ptr[k] for k in range(len(ptr) - 1)], device=device)
    return torch.repeat_interleave(torch.arange(len(ptr) - 1, device=device), counts)


def submanifold_table_t(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> torch.Tensor:
    """int64 neighbour table ``[K, N]`` (:func:`_padded_table_t` without its -1 column)."""
    table = _padded_table_t(coords, kernel_size, dilation)
    return table[:, :table.shape[1] - 1].long()


def _padded_table_t(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1,
                    valid: torch.Tensor = None, sorted_keys: torch.Tensor = None) -> torch.Tensor:
    """Neighbour table ``[K, N]`` of a centred odd kernel: ``T[k, i]`` = row of site ``coords[i] + offset_k``.

    Offsets are ordered (dx, dy, dz) lexicographically from -r to r (see ``kernel_offsets``), so
    row ``K // 2`` is the identity; -1 marks an inactive neighbour; only sites with the same batch
    index are neighbours. Keys are sorted once; each (dx, dy) column of the kernel costs one
    ``searchsorted`` for the start of its z-run, and the next z offsets are read by walking the
    sorted keys (the key of ``z + 1`` is the next entry when it exists). Only half the columns are
    searched: ``j`` is the ``+o`` neighbour of ``i`` exactly when ``i`` is the ``-o`` neighbour of ``j``.
    Every step is a dense tensor op over N (no boolean compaction). Returned as ``[K, N + 1]`` whose
    last column is all -1, so the table is contiguous and flat indices ``k * (N + 1) + i`` address it
    directly; int32 (half the memory traffic of int64; every index op takes it), int64 past 2^31 sites.
    Pass a bool ``valid [K, N + 1]`` to also get the pair mask (``table >= 0``, centre row False)
    filled from the search hits instead of a pass over the table. ``sorted_keys``: the keys of
    ``coords`` when the caller knows they ascend (skips computing and checking them).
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
    index = torch.int32 if n < (1 << 31) - 1 else torch.long
    if n == 0:
        return torch.full((K, 1), -1, dtype=index, device=device)
    keys = coord_keys(coords) if sorted_keys is None else sorted_keys
    rows = torch.arange(n, dtype=index, device=device)
    if sorted_keys is not None or n == 1 or bool((keys[1:] > keys[:-1]).all()):
        # already sorted (a voxeliser's output): sorted positions are the caller's rows
        sorted_keys, order_pad, inverse = keys, None, rows
    else:
        sorted_keys, order = torch.sort(keys)
        order_pad = torch.cat([order, order.new_full((1,), -1)]).to(index)
        inverse = torch.empty_like(rows)
        inverse[order] = rows                      # sorted position of each caller row
    # sentinels past the end let a walk step onto position n without a bounds check
    padded = torch.cat([sorted_keys, sorted_keys.new_full((1,), torch.iinfo(torch.int64).max)])
    # one leading dump slot, then [K, n + 1] (column n: more dump slots for the mirror scatter)
    storage = torch.empty(K * (n + 1) + 1, dtype=index, device=device)
    table = storage[1:].view(K, n + 1)
    table[:K // 2 + 1].fill_(-1)  # rows filled by the mirror scatter; the others are written whole
    if valid is not None:
        valid[:, n] = False
    for ks_, pos, hit in _upper_walk(keys, padded, inverse, ks, dil, presorted=order_pad is None):
        if order_pad is not None:
            pos = order_pad.index_select(0, pos.view(-1)).view(pos.shape)
        # pos where hit, else -1, as (pos + 1) * hit - 1: ~5x faster on CPU than torch.where
        torch.add(pos, 1, out=table[ks_, :n]).mul_(hit).sub_(1)
        if valid is not None:
            valid[ks_, :n] = hit
    # mirror: if j = T[k, i] for k > K // 2 then i = T[K - 1 - k, j]; inactive entries (-1) land
    # in a dump slot (column n of the row before, or the leading slot)
    half = K // 2
    target = torch.empty(n, dtype=torch.long, device=device)
    for r in range(half):
        torch.add(table[half + 1 + r, :n], (half - 1 - r) * (n + 1) + 1, out=target)
        storage.scatter_(0, target, rows)
    table[half, :n] = rows
    table[:, n] = -1
    if valid is not None:
        torch.ge(table[:half], 0, out=valid[:half])
        valid[half] = False
    return table


def _sorted_search(sorted_keys: torch.Tensor, probes: torch.Tensor, rows_sorted: bool = False) -> torch.Tensor:
    """``torch.searchsorted(sorted_keys, probes)`` (int64), identical results.

    On CPU it runs in numpy: when every row of ``probes [C, M]`` ascends (``rows_sorted``), each
    row is merged with the keys by one stable sort of the two runs (timsort merges them in linear
    time; a probe's position is its merged index minus the probes before it), otherwise numpy's
    binary search. 4 x 21 k sorted probes: 0.7 ms merged, 1.1 ms numpy binary search, 1.3-1.5 ms
    torch on two threads.
    """
    if sorted_keys.device.type != "cpu":
        return torch.searchsorted(sorted_keys, probes)
    keys = sorted_keys.numpy()
    if not rows_sorted:
        return torch.from_numpy(np.searchsorted(keys, probes.numpy()))
    m = probes.shape[-1]
    rows = probes.numpy().reshape(-1, m)
    out = np.empty(rows.shape, dtype=np.int64)
    steps = np.arange(m)
    for row, pos in zip(rows, out):
        merged = np.argsort(np.concatenate([row, keys]), kind="stable")   # probe before an equal key
        np.subtract(np.flatnonzero(merged < m), steps, out=pos)
    return torch.from_numpy(out.reshape(probes.shape))


def _upper_walk(keys: torch.Tensor, padded: torch.Tensor, inverse: torch.Tensor, ks, dil, presorted: bool = False):
    """Yield ``(rows, pos, hit)`` for the offsets ``k > K // 2``: ``rows`` is a slice of offsets,
    ``pos [len(rows), N]`` the sorted positions where the neighbours of each site would be and
    ``hit [len(rows), N]`` bool whether they exist (both reused buffers: consume them before the
    next step). ``padded`` = sorted keys + a max sentinel; ``inverse`` = sorted position of each row;
    ``presorted``: ``keys`` themselves ascend (so every probe row does, and the search can merge).

    The (dx, dy) kernel columns after the centre column are walked together as one ``[C, N]``
    batch: one ``searchsorted`` finds where each column's z-run starts, and the z offsets are read
    off the following sorted entries (the key of ``z + 1`` is the next entry when it exists).
    The centre column walks up from the site itself.
    """
    kx, ky, kz = ks
    rx, ry, rz = kx // 2, ky // 2, kz // 2
    dz = dil[2]
    n = keys.shape[0]
    centre = rx * ky + ry
    if rz:
        # own z-run: walk up from the site itself, z offsets 1 .. rz * dz
        probe = keys + 1
        pos = inverse + 1
        hit = torch.empty((1, n), dtype=torch.bool, device=keys.device)
        for m in range(1, rz * dz + 1):
            torch.eq(padded.index_select(0, pos), probe, out=hit[0])
            if m % dz == 0:
                k = centre * kz + rz + m // dz
                yield slice(k, k + 1), pos[None], hit
            if m != rz * dz:
                pos += hit[0]
                probe += 1
    columns = list(range(centre + 1, kx * ky))
    if not columns:
        return
    shifts = torch.tensor([offset_key((c // ky - rx) * dil[0], (c % ky - ry) * dil[1], -rz * dz) for c in columns],
                          device=keys.device)
    probe = keys[None, :] + shifts[:, None]                     # [C, N]
    pos = _sorted_search(padded[:-1], probe, rows_sorted=presorted).to(inverse.dtype)
    hit = torch.empty(probe.shape, dtype=torch.bool, device=keys.device)
    last = dz * (kz - 1)
    first_k = columns[0] * kz
    for m in range(last + 1):
        torch.eq(padded.index_select(0, pos.view(-1)).view(pos.shape), probe, out=hit)
        if m % dz == 0:
            k = first_k + m // dz
            yield slice(k, k + len(columns) * kz, kz), pos, hit
        if m != last:
            pos += hit
            probe += 1


def submanifold_table(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> torch.Tensor:
    """``[N, K]`` neighbour table (a transposed view of :func:`submanifold_table_t`)."""
    return submanifold_table_t(coords, kernel_size, dilation).t()


def build_submanifold_map(coords: torch.Tensor, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> SubmanifoldMap:
    """Kernel map of a submanifold conv (outputs = inputs) from its neighbour table
    (:func:`_padded_table_t`); pair lists and chunk layouts are derived from the table on use.

    Sites not sorted by (batch, x, y, z) get a :class:`ReorderedMap` around the map of the same
    sites sorted, so the conv costs the same in any row order (see :mod:`.row_order`).
    """
    ks = triple(kernel_size, "kernel_size")
    # a 1x1x1 kernel connects each site to itself only: row order cannot matter
    keys, order = sort_keys(coords) if ks != (1, 1, 1) else (None, None)
    if order is not None:
        coords = coords.index_select(0, order.order)
    valid = torch.empty((ks[0] * ks[1] * ks[2], coords.shape[0] + 1), dtype=torch.bool, device=coords.device)
    kmap = SubmanifoldMap(_padded_table_t(coords, ks, dilation, valid, keys), valid)
    return kmap if order is None else ReorderedMap(kmap, order, order)


def _unique_inverse(keys: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
    """``torch.unique(keys, sorted=True, return_inverse=True)`` by one sort and a running count
    (on CPU several times faster for hundreds of thousands of keys)."""
    if keys.numel() == 0:
        return keys, keys.new_zeros(0)
    sorted_keys, order = torch.sort(keys)
    starts = torch.ones_like(sorted_keys, dtype=torch.bool)
    torch.ne(sorted_keys[1:], sorted_keys[:-1], out=starts[1:])
    group = torch.cumsum(starts, 0).sub_(1)
    inverse = torch.empty_like(group).scatter_(0, order, group)
    return sorted_keys[starts], inverse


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
    for axis in range(3):                            # [k_axis, N] per axis, contiguous
        k = torch.arange(ks[axis], device=device)
        num = c[None, :, axis + 1] + pd[axis] - k[:, None] * dl[axis]
        ok = (num % st[axis] == 0) & (num >= 0)
        o = torch.div(num, st[axis], rounding_mode="floor")
        if limit is not None:
            ok &= o < limit[axis]
        outs.append(o)
        oks.append(ok)
    # [kx, ky, kz, N] -> [K, N]: offset-major, so nonzero lists pairs grouped by offset
    vt = (oks[0][:, None, None, :] & oks[1][None, :, None, :] & oks[2][None, None, :, :]).view(K, n)
    # the key of a candidate output (b, ox, oy, oz) is b F^3 + ox F^2 + oy F + oz + const (coord_keys):
    # a broadcast sum over the kernel axes, with no [N, K, 4] candidate tensor
    field = offset_key(0, 1, 0)
    base = coord_keys(torch.stack([c[:, 0]] + [c.new_zeros(n)] * 3, 1))          # b F^3 + const, [N]
    keys_kn = (base[None, None, None, :] + outs[0][:, None, None, :] * (field * field)
               + outs[1][None, :, None, :] * field + outs[2][None, None, :, :])
    flat = vt.view(-1).nonzero().squeeze(1)          # k * N + input row, ascending
    in_idx = torch.remainder(flat, n) if n else flat
    keys = keys_kn.view(-1).index_select(0, flat)
    out_keys, out_idx = _unique_inverse(keys)
    counts = vt.sum(1)
    ptr = [0] + torch.cumsum(counts, 0).tolist()
    kmap = KernelMap(in_idx, out_idx, ptr, n, out_keys.numel(), K, sorted_by="in")
    return keys_to_coords(out_keys), kmap
