"""Kernel-map builds on a real frame: the SubM and strided maps of the KITTI CenterPoint sparse encoder.

The KITTI frame 000000 (``../shared/data``; a synthetic KITTI-sized cloud without it) is voxelised
with the KITTI config's grid (0.05 x 0.05 x 0.1 m over [0, 70.4] x [-40, 40] x [-3, 1] m), sorted by
the voxeliser, and each map is built from scratch ``--repeat`` times (median):

* ``subm k3``: the 3x3x3 submanifold map of the full-resolution voxels;
* ``strided k3 s2 p1``: the encoder's downsampling conv;
* ``strided k2 s2``: a MinkUNet-style downsampling;
* ``strided k(1,1,3) s(1,1,2)``: the encoder's output conv along z.
"""
from __future__ import annotations

import sys

import torch

from .common import markdown_table, median_time, write_section

CASES = [("subm k3", None), ("strided k3 s2 p1", (3, 2, 1)), ("strided k2 s2", (2, 2, 0)),
         ("strided k(1,1,3) s(1,1,2)", ((1, 1, 3), (1, 1, 2), 0))]


def add_arguments(parser):
    parser.add_argument("--repeat", type=int, default=7)


def kitti_voxels():
    """``(coords int32 [V, 4], grid_size, source)`` of the KITTI frame at the KITTI config's grid."""
    from lidar3d.ops.voxelize import voxelize
    from .detection import kitti_points

    pts, source = kitti_points()
    p = torch.from_numpy(pts)
    vox = voxelize(torch.cat([p.new_zeros(len(p), 1), p], 1), [0.05, 0.05, 0.1], [0.0, -40.0, -3.0, 70.4, 40.0, 1.0])
    return vox.coords, vox.grid_size, source


def run(args):
    from lidar3d.sparse import build_strided_map, build_submanifold_map

    coords, grid, source = kitti_voxels()
    rows = []
    for name, geometry in CASES:
        if geometry is None:
            fn = lambda: build_submanifold_map(coords, 3)  # noqa: E731
        else:
            fn = lambda g=geometry: build_strided_map(coords, *g, spatial_shape=grid)  # noqa: E731
        rows.append(dict(map=name, voxels=int(coords.shape[0]), ms=1e3 * median_time(fn, repeat=args.repeat)))
        print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"Kernel-map builds from scratch on {source} voxelised at the KITTI grid, "
                f"{torch.get_num_threads()} threads, median of {args.repeat}.\n\n" + markdown_table(rows))
        write_section("Kernel maps on a KITTI frame (tools/benchmarks/kernel_maps.py)", body,
                      "python tools/benchmark.py kernel_maps " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
