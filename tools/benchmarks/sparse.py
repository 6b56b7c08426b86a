"""Sparse conv: SubMConv3d 3x3x3 (ours vs spconv 2.x when it imports), kernel maps, memory, map reuse.

Voxels lie on surfaces (floor, walls and spheres of a room, ``tools/benchmarks/surface_scene.py``),
sorted by (batch, x, y, z) like a voxeliser's output. Each case is timed with our layer and with
spconv interleaved in the same process (the machine may be shared): ``--repeat`` rounds, each
running a block of calls per library and case (one untimed, ``--block`` timed; see ``_bench_case``),
with more rounds for small cases (``--min-seconds``), medians.

* ``fresh``: build the kernel map and run the forward (a new tensor every call);
* ``cached``: forward with the map already built; ``fwd_bwd``: cached forward + backward;
* ``map``: our kernel-map build alone; ``saved_MB``: what autograd saves for backward.
"""
from __future__ import annotations

import os
import time

import torch

from benchmarks.common import SavedTensorBytes, markdown_table, median_time, write_section
from lidar3d.utils import strict_json


def add_arguments(parser):
    parser.add_argument("--sizes", type=int, nargs="+", default=[20000, 100000, 300000])
    parser.add_argument("--channels", type=int, nargs="+", default=[32, 64])
    parser.add_argument("--repeat", type=int, default=5, help="rounds; each times --block calls per library")
    parser.add_argument("--block", type=int, default=2, help="timed calls per library, case and round")
    parser.add_argument("--min-seconds", type=float, default=3.0,
                        help="keep adding rounds until a case has been timed this long (small cases)")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--no-spconv", action="store_true", help="skip the spconv comparison")


def _spconv():
    try:
        import spconv.pytorch as spconv
        import spconv.pytorch.ops as spops
    except Exception:  # noqa: BLE001 - optional benchmark-only dependency, any import failure means absent
        return None
    if not torch.cuda.is_available():
        spops.get_current_stream = lambda: 0  # its CPU backward asks for a CUDA stream otherwise
    return spconv


def _sorted_scene(n, device):
    from lidar3d.sparse import coord_keys
    from benchmarks.surface_scene import surface_voxels
    coords = surface_voxels(n, batch_size=1, seed=0)
    return coords[torch.argsort(coord_keys(coords))].to(device)


def _bench_case(coords, c, args, spconv):
    from lidar3d.sparse import SparseTensor, SubMConv3d, build_submanifold_map
    device = coords.device
    n = coords.shape[0]
    torch.manual_seed(0)
    feats = torch.randn(n, c, device=device)
    ours = SubMConv3d(c, c, 3).to(device)
    base = SparseTensor(feats, coords)
    ours(base)  # builds and caches the map
    row = dict(voxels=n, channels=c)
    fns = {}
    fns["map"] = lambda: build_submanifold_map(coords)
    fns["fresh"] = lambda: ours(SparseTensor(feats, coords))
    fns["cached"] = lambda: ours(base)
    grad_feats = feats.clone().requires_grad_()
    cached_grad = base.replace_feature(grad_feats)

    def fwd_bwd():
        ours(cached_grad).features.sum().backward()
    fns["fwd_bwd"] = fwd_bwd
    sp = {}
    if spconv is not None:
        ind = coords[:, [0, 3, 2, 1]].contiguous()
        shape = (coords[:, 1:].max(0).values + 1).tolist()[::-1]
        ref = spconv.SubMConv3d(c, c, 3, bias=False, indice_key="bench").to(device)
        with torch.no_grad():  # same weights: ours [K(x,y,z), Cin, Cout] -> spconv [Cout, kz, ky, kx, Cin]
            ref.weight.copy_(ours.weight.view(3, 3, 3, c, c).permute(4, 2, 1, 0, 3))
        sp_base = spconv.SparseConvTensor(feats, ind, shape, 1)
        warm = ref(sp_base)
        sp_cached = warm.replace_feature(feats)
        with torch.no_grad():
            out_sp = ref(spconv.SparseConvTensor(feats, ind, shape, 1)).features
            out_ours = ours(base).features
        row["max_abs_diff"] = float((out_sp - out_ours).abs().max())
        sp["fresh"] = lambda: ref(spconv.SparseConvTensor(feats, ind, shape, 1))
        sp["cached"] = lambda: ref(sp_cached)
        sp_grad = warm.replace_feature(grad_feats)

        def sp_fwd_bwd():
            ref(sp_grad).features.sum().backward()
        sp["fwd_bwd"] = sp_fwd_bwd
    # Each round runs, per case, a block of calls of each library (order alternating by round): one
    # untimed call, then --block timed ones. The two libraries bring separate OpenMP runtimes whose
    # idle worker spins for ~5 ms after a call; on 2 cores the first call after a switch shares a
    # core with the other library's spinning worker (ours +1.5 ms at 21 k, spconv about unaffected),
    # which neither library sees when it runs alone. The untimed call absorbs that.
    # Small cases run more rounds (until --min-seconds have passed), so that their medians span as
    # much of the shared host's noise as the large ones do.
    times = {k: [] for k in fns}
    sp_times = {k: [] for k in sp}
    start, r = time.perf_counter(), 0
    while r < args.repeat or time.perf_counter() - start < args.min_seconds:
        r += 1
        for name in fns:
            blocks = [(fns[name], times[name])] + ([(sp[name], sp_times[name])] if name in sp else [])
            for fn, out in (blocks if r % 2 else blocks[::-1]):
                fn()
                out += [median_time(fn, repeat=1, warmup=0, device=device) for _ in range(args.block)]
    for name, ts in times.items():
        row[f"{name}_ms"] = 1e3 * sorted(ts)[len(ts) // 2]
    for name, ts in sp_times.items():
        row[f"spconv_{name}_ms"] = 1e3 * sorted(ts)[len(ts) // 2]
        row[f"ratio_{name}"] = row[f"{name}_ms"] / row[f"spconv_{name}_ms"]
    with SavedTensorBytes() as saved:
        out = ours(cached_grad)
    out.features.sum().backward()
    row["saved_MB"] = saved.bytes / 2 ** 20
    row["saved_B_per_voxel"] = saved.bytes / n
    return row


def _minkunet_stack(device):
    """One forward of a MinkUNet-sized encoder-decoder (MinkUNet34 widths), counting map builds."""
    from lidar3d.sparse import (SparseBatchNorm, SparseConv3d, SparseInverseConv3d, SparseReLU,
                                SparseSequential, SparseTensor, SubMConv3d)
    widths, blocks = [32, 64, 128, 256], [3, 4, 6, 3]
    layers, c = [SubMConv3d(4, 32, 3), SparseBatchNorm(32), SparseReLU()], 32
    for level, (w, b) in enumerate(zip(widths, blocks)):
        layers += [SparseConv3d(c, c, 2, stride=2, indice_key=f"down{level}"), SparseBatchNorm(c), SparseReLU()]
        for _ in range(2 * b):
            layers += [SubMConv3d(c, w, 3), SparseBatchNorm(w), SparseReLU()]
            c = w
    for level, w in reversed(list(enumerate([96, 96, 128, 256]))):
        layers += [SparseInverseConv3d(c, w, 2, indice_key=f"down{level}"), SparseBatchNorm(w), SparseReLU()]
        for _ in range(2):
            layers += [SubMConv3d(w, w, 3), SparseBatchNorm(w), SparseReLU()]
        c = w
    net = SparseSequential(*layers).to(device).eval()
    coords = _sorted_scene(100000, device)
    x = SparseTensor(torch.randn(len(coords), 4, device=device), coords)
    with torch.no_grad():
        t = median_time(lambda: net(SparseTensor(x.features, coords)), repeat=3, warmup=1, device=device)
        probe = SparseTensor(x.features, coords)
        net(probe)
    convs = sum(isinstance(m, (SubMConv3d, SparseConv3d, SparseInverseConv3d)) for m in net)
    return dict(voxels=len(coords), conv_layers=convs, forward_ms=1e3 * t,
                maps_built=probe.cache.shared.total_builds(), builds=dict(probe.cache.shared.builds))


def run(args):
    spconv = None if args.no_spconv else _spconv()
    load_before = os.getloadavg()[0]
    rows = []
    for n in args.sizes:
        coords = _sorted_scene(n, args.device)
        for c in args.channels:
            row = _bench_case(coords, c, args, spconv)
            rows.append(row)
            print(strict_json.dumps(row), flush=True)
    stack = _minkunet_stack(args.device)
    load = (load_before, os.getloadavg()[0])  # 1-minute load average: the machine may be shared
    result = dict(device=args.device, spconv=spconv is not None, submconv=rows, minkunet_stack=stack,
                  load_average=load)
    if not args.no_write:
        cols = ["voxels", "channels", "map_ms", "fresh_ms", "cached_ms", "fwd_bwd_ms"]
        if spconv is not None:
            cols += ["spconv_fresh_ms", "spconv_cached_ms", "spconv_fwd_bwd_ms", "ratio_fresh", "ratio_cached",
                     "ratio_fwd_bwd", "max_abs_diff"]
        cols += ["saved_MB", "saved_B_per_voxel"]
        body = ("SubMConv3d 3x3x3 C->C on surface voxels (room: floor, walls, spheres), "
                f"device {args.device}; times in ms are medians of at least {args.repeat} rounds (more until a case "
                f"has run {args.min_seconds:g} s) x {args.block} calls, the "
                "libraries interleaved in blocks (one untimed call per block absorbs the other library's "
                "spinning OpenMP worker); "
                "ratio = ours / spconv 2.3.8 (< 1 is faster); saved = bytes autograd keeps for backward; "
                "max_abs_diff = ours vs spconv output (spconv's CPU conv is not deterministic with more than "
                "one thread: identical calls differ by up to ~0.7, so large values there are spconv's).\n\n"
                + markdown_table(rows, cols)
                + f"\nMinkUNet-sized stack (MinkUNet34 widths, {stack['conv_layers']} sparse convs, "
                  f"{stack['voxels']} voxels, eval forward): {stack['forward_ms']:.0f} ms, kernel maps built "
                  f"{stack['maps_built']} ({stack['builds']}).\n"
                + f"\n1-minute load average {load[0]:.2f} at the start and {load[1]:.2f} at the end of the run "
                  f"(2-core machine shared with other jobs; ratios move when it is loaded).\n")
        import sys
        write_section("Sparse convolution (tools/benchmarks/sparse.py)", body,
                      "python tools/benchmark.py sparse " + " ".join(sys.argv[2:]))
    return result
