"""What each sparse-conv speed lever buys: a whole MinkUNet with every lever on against the same
network with one lever off, side by side in one process.

Levers (``lidar3d/sparse``):

* ``chunk budget``: one budget of ``CHUNK_PAIRS`` pairs per destination chunk for every conv; off =
  the cache-sized budget of ``2**21 / max(C_in, C_out)`` pairs, which gives every width its own
  chunk layout and wide convs short per-offset GEMMs;
* ``eager tiling``: kernels of more than ``EAGER_TILE_MIN_OFFSETS`` offsets (the k5 stem) run tiled
  from their first conv; off = untiled until a map's second conv.

``eval`` is a no-grad forward and ``train`` a forward + backward, each building every kernel map in
the call; ``ratio`` = on / off (< 1: the lever helps). Medians of ``--repeat`` rounds x ``--block``
calls, the two settings alternating in blocks.
"""
from __future__ import annotations

import contextlib
import sys
import time

import torch

from benchmarks.common import markdown_table, side_by_side, write_section


def add_arguments(parser):
    parser.add_argument("--depth", type=int, default=18, help="MinkUNet depth")
    parser.add_argument("--inputs", default="5:40000,2:150000", help="comma-separated VOXEL_CM:POINTS")
    parser.add_argument("--levers", default="chunk budget,eager tiling",
                        help="comma-separated subset of the levers")
    parser.add_argument("--repeat", type=int, default=3, help="rounds; each times --block calls per setting")
    parser.add_argument("--block", type=int, default=2)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


@contextlib.contextmanager
def lever_off(name):
    """The network as it runs with lever ``name`` switched off (module settings restored after)."""
    from lidar3d.sparse import conv_function, kernel_map

    settings = {"chunk budget": (conv_function, "chunk_pairs",
                                 lambda c_in, c_out: max(256, (1 << 21) // max(1, c_in, c_out))),
                "eager tiling": (kernel_map, "EAGER_TILE_MIN_OFFSETS", 1 << 30)}
    if name not in settings:
        raise KeyError(f"sparse_levers: unknown lever {name!r}; known: {sorted(settings)}")
    module, attr, value = settings[name]
    saved = getattr(module, attr)
    setattr(module, attr, value)
    try:
        yield
    finally:
        setattr(module, attr, saved)


def run(args):
    from benchmarks.models import room_voxels
    from lidar3d.models.backbones.minkunet import MinkUNet
    from lidar3d.sparse import SparseTensor

    device = torch.device(args.device)
    start = time.perf_counter()
    torch.manual_seed(0)
    net = MinkUNet(in_channels=6, depth=args.depth).to(device)
    levers = [name.strip() for name in args.levers.split(",") if name.strip()]
    rows = []
    for spec in [s for s in args.inputs.split(",") if s]:
        cm, points = spec.split(":")
        coords, feats = room_voxels(1, int(points), float(cm) / 100, device)
        for case in ("eval", "train"):
            net.train(case == "train")

            def call():
                x = SparseTensor(feats, coords)
                if case == "train":
                    net(x).features.square().mean().backward()
                    return
                with torch.no_grad():
                    net(x)
            for lever in levers:
                seconds = side_by_side({"on": call, "off": call}, args.repeat, args.block, device,
                                       contexts={"off": lambda: lever_off(lever)})
                on, off = seconds["on"], seconds["off"]
                rows.append(dict(lever=lever, input=f"{float(cm):g} cm, {int(points) // 1000}k", voxels=len(coords),
                                 case=case, on_ms=1e3 * on, off_ms=1e3 * off, ratio=on / off))
                print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"MinkUNet{args.depth} on one SimRooms val room at each input, device {device.type}, "
                f"{torch.get_num_threads()} threads: every lever on against one lever off (see "
                "`tools/benchmarks/sparse_levers.py` for what each is), medians of "
                f"{args.repeat} rounds x {args.block} calls, the settings alternating in blocks; ratio = on / "
                "off (< 1: the lever helps).\n\n" + markdown_table(rows)
                + f"\nRun time {time.perf_counter() - start:.0f} s.\n")
        write_section("Sparse convolution: what each speed lever buys (tools/benchmarks/sparse_levers.py)", body,
                      "python tools/benchmark.py sparse_levers " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
