"""How close MinkUNet's sparse convs run to the machine's GEMM rate: GFLOP/s of each conv shape in
an eval forward, against sgemm 1024^3 on the same threads.

Every ``apply_kernel_map`` call of one forward (fresh maps, as in a real step) is timed and grouped
by (kernel volume, C_in -> C_out, sites); its flops are ``2 x pairs x C_in x C_out`` with the
submanifold centre counted as N pairs. Per shape: the median over ``--repeat`` forwards of its summed
time. ``of sgemm`` = GFLOP/s / sgemm GFLOP/s: a conv near 1.0 is at the floor of its flops, whatever
its gathers and sums cost; the time of map builds and layouts is in the forward, not in these rows.

``GEMM ms`` replays each call's GEMMs alone, right after it: the same chunk layout's per-offset
products (or tiled ``bmm``, its per-tile weights gathered beforehand) and the centre-offset matmul
on scratch rows allocated beforehand, with no gather and no sum.
``GEMM share`` = GEMM ms / ms is the part of a conv's time that gather-GEMM-scatter cannot remove;
the rest is the gathers, the per-chunk sums and the Python between them.
"""
from __future__ import annotations

import contextlib
import statistics
import sys
import time
from collections import defaultdict

import torch

from benchmarks.common import markdown_table, sgemm_gflops, sync, write_section


def add_arguments(parser):
    parser.add_argument("--depth", type=int, default=18, help="MinkUNet depth")
    parser.add_argument("--inputs", default="5:40000,2:40000", help="comma-separated VOXEL_CM:POINTS")
    parser.add_argument("--repeat", type=int, default=3, help="timed forwards per input (after one warm-up)")
    parser.add_argument("--top", type=int, default=8, help="conv shapes listed per input (by time)")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


def gemms_alone(features, weight, kmap, transposed=False):
    """A call that runs the GEMMs of one ``apply_kernel_map`` call through its (already built) chunk
    layout on scratch rows; the scratch is allocated and touched here, so the call times GEMMs only."""
    from lidar3d.sparse import conv_function

    c_in, c_out = weight.shape[1], weight.shape[2]
    layout = kmap.conv_layout(transposed, conv_function.chunk_pairs(c_in, c_out),
                              conv_function.tile_rows(c_in, c_out, features.device))
    most = max([rows for _, _, _, rows, *_ in layout.chunks] + [1])
    rows_in, products = features.new_zeros((most, c_in)), features.new_zeros((most, c_out))
    out = features.new_zeros((kmap.n_in if transposed else kmap.n_out, c_out))
    weights = weight.unbind(0)
    tiles = {c: weight.index_select(0, tile_k) for c, (*_, tile_k) in enumerate(layout.chunks) if tile_k is not None}

    def call():
        for c, (r0, r1, _, rows, segments, _, _, tile_k) in enumerate(layout.chunks):
            if kmap.identity_offset is not None:
                torch.mm(features[r0:r1], weights[kmap.identity_offset], out=out[r0:r1])
            if rows == 0:
                continue
            if tile_k is not None:
                torch.bmm(rows_in[:rows].view(-1, layout.tile, c_in), tiles[c],
                          out=products[:rows].view(-1, layout.tile, c_out))
            else:
                for k, s, e in segments:
                    torch.mm(rows_in[s:e], weights[k], out=products[s:e])
    return call


@contextlib.contextmanager
def conv_timer(records, device):
    """Append ``(K, C_in, C_out, sites, pairs, seconds, GEMM seconds)`` for every ``apply_kernel_map`` call."""
    from lidar3d.sparse import conv_function

    inner = conv_function.apply_kernel_map

    def timed(features, weight, kmap, transposed=False, grad_weight_from=None):
        sync(device)
        t = time.perf_counter()
        out = inner(features, weight, kmap, transposed, grad_weight_from)
        sync(device)
        seconds = time.perf_counter() - t
        gemm_seconds = None
        if grad_weight_from is None:
            gemms = gemms_alone(features, weight, kmap, transposed)
            sync(device)
            t = time.perf_counter()
            gemms()
            sync(device)
            gemm_seconds = time.perf_counter() - t
        records.append((weight.shape[0], weight.shape[1], weight.shape[2], features.shape[0], kmap.num_pairs(),
                        seconds, gemm_seconds))
        return out
    conv_function.apply_kernel_map = timed
    try:
        yield
    finally:
        conv_function.apply_kernel_map = inner


@contextlib.contextmanager
def map_build_timer(seconds, device):
    """Append the seconds of every kernel-map build (a ``KernelMapCache`` miss) to ``seconds``."""
    from lidar3d.sparse.kernel_map_cache import KernelMapCache

    inner = KernelMapCache.get

    def get(self, key, builder):
        def timed_builder():
            sync(device)
            t = time.perf_counter()
            out = builder()
            sync(device)
            seconds.append(time.perf_counter() - t)
            return out
        return inner(self, key, timed_builder)
    KernelMapCache.get = get
    try:
        yield
    finally:
        KernelMapCache.get = inner


def run(args):
    from benchmarks.models import room_voxels
    from lidar3d.models.backbones.minkunet import MinkUNet
    from lidar3d.sparse import SparseTensor

    device = torch.device(args.device)
    start = time.perf_counter()
    gemm = sgemm_gflops() if device.type == "cpu" else None
    torch.manual_seed(0)
    net = MinkUNet(in_channels=6, depth=args.depth).to(device).eval()
    rows = []
    for spec in [s for s in args.inputs.split(",") if s]:
        cm, points = spec.split(":")
        coords, feats = room_voxels(1, int(points), float(cm) / 100, device)
        per_shape = defaultdict(list)           # shape -> summed seconds of each forward
        per_shape_gemm = defaultdict(list)      # shape -> summed seconds of its GEMMs alone
        flops, calls = {}, {}
        for r in range(args.repeat + 1):
            records = []
            with torch.no_grad(), conv_timer(records, device):
                net(SparseTensor(feats, coords))
            if r == 0:
                continue                        # warm-up
            summed, summed_gemm = defaultdict(float), defaultdict(float)
            for K, c_in, c_out, sites, pairs, seconds, gemm_seconds in records:
                key = (K, c_in, c_out, sites)
                summed[key] += seconds
                summed_gemm[key] += gemm_seconds
                if r == 1:
                    flops[key] = flops.get(key, 0) + 2 * pairs * c_in * c_out
                    calls[key] = calls.get(key, 0) + 1
            for key, seconds in summed.items():
                per_shape[key].append(seconds)
                per_shape_gemm[key].append(summed_gemm[key])
        shapes = {key: statistics.median(v) for key, v in per_shape.items()}
        gemms = {key: statistics.median(v) for key, v in per_shape_gemm.items()}
        label = f"{float(cm):g} cm, {int(points) // 1000}k"
        ranked = sorted(shapes, key=shapes.get, reverse=True)
        for key in ranked[:args.top]:
            K, c_in, c_out, sites = key
            rate = flops[key] / shapes[key] / 1e9
            rows.append({"input": label, "conv": f"K={K} {c_in}->{c_out}", "sites": sites, "calls": calls[key],
                         "GFLOP": flops[key] / 1e9, "ms": 1e3 * shapes[key], "GFLOP/s": rate,
                         "of sgemm": rate / gemm if gemm else None, "GEMM ms": 1e3 * gemms[key],
                         "GEMM share": gemms[key] / shapes[key]})
        total_s, total_f, total_g = sum(shapes.values()), sum(flops.values()), sum(gemms.values())
        rows.append({"input": label, "conv": "all convs", "sites": len(coords), "calls": sum(calls.values()),
                     "GFLOP": total_f / 1e9, "ms": 1e3 * total_s, "GFLOP/s": total_f / total_s / 1e9,
                     "of sgemm": total_f / total_s / 1e9 / gemm if gemm else None, "GEMM ms": 1e3 * total_g,
                     "GEMM share": total_g / total_s})
        print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"MinkUNet{args.depth} eval forward on one SimRooms val room at each input, device {device.type}, "
                f"{torch.get_num_threads()} threads; the {args.top} conv shapes that take longest, then all convs. "
                + (f"sgemm 1024^3 on this machine: {gemm:.0f} GFLOP/s. " if gemm else "")
                + f"Medians of {args.repeat} forwards.\n\n" + markdown_table(rows)
                + f"\nRun time {time.perf_counter() - start:.0f} s.\n")
        write_section("Sparse convolution: GEMM rate of MinkUNet's convs (tools/benchmarks/sparse_flops.py)", body,
                      "python tools/benchmark.py sparse_flops " + " ".join(sys.argv[2:]))
    return dict(rows=rows, sgemm_gflops=gemm)
