"""Input row order: SubMConv3d and a whole MinkUNet on sites sorted by (batch, x, y, z) vs in random order.

A SparseTensor may be built from coordinates in any row order; the convs permute the rows into
sorted order and back (``lidar3d/sparse/row_order.py``). Both orders of the same sites are timed
side by side: ``--repeat`` rounds, each running a block of calls per order (alternating which
goes first), medians. ``ratio`` = random / sorted (1.0 = order does not matter).

* SubMConv3d 3x3x3 C->C on surface voxels: ``fresh`` (map built + forward), ``cached`` (map built
  already), ``fwd_bwd`` (cached forward + backward);
* MinkUNet (eval forward and train step, fresh maps every call) on one SimRooms val room.
"""
from __future__ import annotations

import sys
import time

import torch

from benchmarks.common import markdown_table, side_by_side, write_section


def add_arguments(parser):
    parser.add_argument("--sizes", type=int, nargs="+", default=[20000, 100000])
    parser.add_argument("--channels", type=int, default=32)
    parser.add_argument("--depth", type=int, default=18, help="MinkUNet depth of the whole-network rows")
    parser.add_argument("--points", type=int, default=40000, help="points of the SimRooms room (5 cm voxels)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds; each times --block calls per order")
    parser.add_argument("--block", type=int, default=2)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


def _row(what, voxels, case, seconds):
    row = dict(what=what, voxels=voxels, case=case, sorted_ms=1e3 * seconds["sorted"],
               random_ms=1e3 * seconds["random"], ratio=seconds["random"] / seconds["sorted"])
    print(row, flush=True)
    return row


def _conv_rows(n, args, device):
    from benchmarks.surface_scene import surface_voxels
    from lidar3d.sparse import SparseTensor, SubMConv3d, coord_keys

    c = args.channels
    coords = surface_voxels(n, batch_size=1, seed=0)
    coords = coords[torch.argsort(coord_keys(coords))].to(device)
    perm = torch.randperm(len(coords), generator=torch.Generator().manual_seed(0)).to(device)
    torch.manual_seed(0)
    feats = torch.randn(len(coords), c, device=device)
    conv = SubMConv3d(c, c, 3).to(device)
    inputs = {"sorted": (feats, coords), "random": (feats[perm].contiguous(), coords[perm].contiguous())}
    rows = []
    for case in ("fresh", "cached", "fwd_bwd"):
        fns = {}
        for order, (f, co) in inputs.items():
            base = SparseTensor(f, co)
            with torch.no_grad():
                conv(base)                                   # builds the map (fresh ignores it)
            grad_base = base.replace_feature(f.clone().requires_grad_())

            def call(f=f, co=co, base=base, grad_base=grad_base):
                if case == "fwd_bwd":
                    conv(grad_base).features.sum().backward()
                    return
                with torch.no_grad():
                    conv(SparseTensor(f, co) if case == "fresh" else base)
            fns[order] = call
        rows.append(_row(f"SubMConv3d {c}->{c}", len(coords), case, side_by_side(fns, args.repeat, args.block, device)))
    return rows


def _network_rows(args, device):
    from benchmarks.models import room_voxels
    from lidar3d.models.backbones.minkunet import MinkUNet
    from lidar3d.sparse import SparseTensor

    coords, feats = room_voxels(1, args.points, 0.05, device)
    perm = torch.randperm(len(coords), generator=torch.Generator().manual_seed(0)).to(device)
    torch.manual_seed(0)
    net = MinkUNet(in_channels=feats.shape[1], depth=args.depth).to(device)
    inputs = {"sorted": (feats, coords), "random": (feats[perm].contiguous(), coords[perm].contiguous())}
    rows = []
    for case in ("eval forward", "train step"):
        net.train(case == "train step")
        fns = {}
        for order, (f, co) in inputs.items():
            def call(f=f, co=co):
                if case == "train step":
                    net(SparseTensor(f, co)).features.square().mean().backward()
                    return
                with torch.no_grad():
                    net(SparseTensor(f, co))
            fns[order] = call
        rows.append(_row(f"MinkUNet{args.depth}", len(coords), case, side_by_side(fns, args.repeat, args.block, device)))
    return rows


def run(args):
    device = torch.device(args.device)
    start = time.perf_counter()
    rows = [row for n in args.sizes for row in _conv_rows(n, args, device)] + _network_rows(args, device)
    if not args.no_write:
        body = (f"The same sites, sorted by (batch, x, y, z) and in one random row order, device {device.type}; "
                f"times are medians of {args.repeat} rounds x {args.block} calls, the two orders interleaved in "
                "blocks; ratio = random / sorted. `fresh` builds the kernel map in the call; the MinkUNet rows "
                f"({args.points}-point SimRooms room, 5 cm voxels) build every map in the call.\n\n"
                + markdown_table(rows, ["what", "voxels", "case", "sorted_ms", "random_ms", "ratio"])
                + f"\nRun time {time.perf_counter() - start:.0f} s.\n")
        write_section("Sparse convolution: input row order (tools/benchmarks/sparse_order.py)", body,
                      "python tools/benchmark.py sparse_order " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
