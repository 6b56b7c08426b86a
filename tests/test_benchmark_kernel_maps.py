"""The kernel-map benchmark builds every map of its table on the KITTI-grid voxels."""
from _benchmark_args import load, parse

kernel_maps = load("kernel_maps")


def test_kernel_maps_times_each_case_on_the_same_voxels():
    rows = kernel_maps.run(parse(kernel_maps, ["--repeat", "1"]))["rows"]
    assert [r["map"] for r in rows] == [name for name, _ in kernel_maps.CASES]
    assert len({r["voxels"] for r in rows}) == 1 and rows[0]["voxels"] > 1000
    assert all(r["ms"] > 0 for r in rows)
