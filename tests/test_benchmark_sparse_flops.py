"""The GEMM-rate benchmark times every conv of a MinkUNet forward and restores the conv function."""
from _benchmark_args import load, parse

sparse_flops = load("sparse_flops")


def test_every_conv_is_counted_and_the_conv_function_restored():
    from lidar3d.sparse import conv_function

    inner = conv_function.apply_kernel_map
    args = parse(sparse_flops, ["--depth", "14", "--inputs", "10:3000", "--repeat", "1", "--top", "3",
                                "--device", "cpu"])
    out = sparse_flops.run(args)
    rows = out["rows"]
    assert conv_function.apply_kernel_map is inner
    assert [r["conv"] for r in rows][-1] == "all convs" and len(rows) == 4
    total = rows[-1]
    assert total["calls"] > sum(r["calls"] for r in rows[:-1]) > 0
    assert total["GFLOP"] > sum(r["GFLOP"] for r in rows[:-1]) > 0
    assert abs(total["of sgemm"] - total["GFLOP/s"] / out["sgemm_gflops"]) < 1e-9
    assert [r["ms"] for r in rows[:-1]] == sorted((r["ms"] for r in rows[:-1]), reverse=True)
    assert all(0 < r["GEMM ms"] and 0 < r["GEMM share"] < 2 for r in rows)
    assert abs(total["GEMM ms"] - total["GEMM share"] * total["ms"]) < 1e-6 * total["ms"]
