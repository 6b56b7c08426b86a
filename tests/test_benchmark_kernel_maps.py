"""The kernel-map benchmark builds every map of its table on the KITTI-grid voxels."""
import argparse
import os
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
from benchmarks import kernel_maps  # noqa: E402

sys.path.pop(0)


def test_kernel_maps_times_each_case_on_the_same_voxels():
    parser = argparse.ArgumentParser()
    kernel_maps.add_arguments(parser)
    args = parser.parse_args(["--repeat", "1"])
    args.no_write = True
    rows = kernel_maps.run(args)["rows"]
    assert [r["map"] for r in rows] == [name for name, _ in kernel_maps.CASES]
    assert len({r["voxels"] for r in rows}) == 1 and rows[0]["voxels"] > 1000
    assert all(r["ms"] > 0 for r in rows)
