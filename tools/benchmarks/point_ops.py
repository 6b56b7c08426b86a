"""Point ops at the sizes PointNet++ and 3DETR train with: farthest point sampling, ball query, kNN.

Inputs are SimRooms val rooms (one per batch sample) sampled to the config's points per room, on
``--device``. Each case runs ``--repeat`` times after one untimed call (median):

* ``fps``: ``farthest_point_sample`` of the set-abstraction centres (3DETR CPU config: 4 x 10k -> 512;
  PointNet++ CPU config, first level: 4 x 8192 -> 1024; 3DETR full size: 8 x 40k -> 2048);
* ``ball_query``: the groups of those centres (3DETR: r = 0.2 m, 64 points; PointNet++: 0.1 m, 32);
* ``knn``: PointNet++'s last feature propagation (3 nearest of 1024 centres for 8192 points).
"""
from __future__ import annotations

import sys

import torch

from .common import markdown_table, median_time, write_section

#: (case, rooms, points per room, centres, ball radius m, ball size): what each config runs
CASES = [("3detr_cpu", 4, 10000, 512, 0.2, 64),            # 3detr_simrooms_cpu.py
         ("pointnet2_cpu", 4, 8192, 1024, 0.1, 32),        # pointnet2_ssg_simrooms_seg_cpu.py, level 1
         ("3detr_full", 8, 40000, 2048, 0.2, 64)]          # 3detr_simrooms.py


def add_arguments(parser):
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--cases", default=",".join(c[0] for c in CASES),
                        help="comma-separated subset of the case names")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


def room_batch(rooms: int, points: int, device) -> (torch.Tensor, torch.Tensor):
    """``(xyz [rooms * points, 3], batch [rooms * points])`` from SimRooms val rooms 0..rooms-1."""
    from lidar3d.datasets.synthetic.sim_rooms import SimRooms

    ds = SimRooms(split="val", num_samples=rooms, num_points=points, seed=0)
    xyz = torch.cat([torch.as_tensor(ds.get_sample(i)["points"][:, :3], dtype=torch.float32) for i in range(rooms)])
    return xyz.to(device), torch.arange(rooms, device=device).repeat_interleave(points)


def run(args):
    from lidar3d.ops import ball_query, farthest_point_sample, knn

    device = torch.device(args.device)
    wanted = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = set(wanted) - {c[0] for c in CASES}
    if unknown:
        raise KeyError(f"point_ops: unknown cases {sorted(unknown)}; known: {[c[0] for c in CASES]}")
    rows = []
    for name, rooms, points, centres, radius, group in [c for c in CASES if c[0] in wanted]:
        xyz, batch = room_batch(rooms, points, device)
        idx = farthest_point_sample(xyz, batch, centres)
        new_xyz, new_batch = xyz[idx], batch[idx]
        timings = {"fps": lambda: farthest_point_sample(xyz, batch, centres),
                   "ball_query": lambda: ball_query(new_xyz, xyz, radius, group, new_batch, batch)}
        if name.startswith("pointnet2"):
            timings["knn"] = lambda: knn(xyz, new_xyz, 3, batch, new_batch)
        for op, fn in timings.items():
            rows.append(dict(case=name, op=op, rooms=rooms, points=points, centres=centres,
                             ms=1e3 * median_time(fn, repeat=args.repeat, device=device)))
            print(rows[-1], flush=True)
    if not args.no_write:
        body = (f"SimRooms val rooms, device {device.type}, {torch.get_num_threads()} threads, median of "
                f"{args.repeat} calls after one untimed (see `tools/benchmarks/point_ops.py` for the cases).\n\n"
                + markdown_table(rows))
        write_section("Point ops at training sizes (tools/benchmarks/point_ops.py)", body,
                      "python tools/benchmark.py point_ops " + " ".join(sys.argv[2:]))
    return dict(rows=rows)
