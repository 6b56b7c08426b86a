"""The input-row-order benchmark runs both orders of the same sites and reports their ratio."""
from _benchmark_args import load, parse

sparse_order = load("sparse_order")


def test_sparse_order_times_both_orders_of_every_case():
    args = parse(sparse_order, ["--sizes", "2000", "--points", "3000", "--depth", "14", "--repeat", "1",
                                "--block", "1", "--device", "cpu"])
    rows = sparse_order.run(args)["rows"]
    assert [(r["what"], r["case"]) for r in rows] == [
        ("SubMConv3d 32->32", "fresh"), ("SubMConv3d 32->32", "cached"), ("SubMConv3d 32->32", "fwd_bwd"),
        ("MinkUNet14", "eval forward"), ("MinkUNet14", "train step")]
    for r in rows:
        assert r["sorted_ms"] > 0 and r["random_ms"] > 0
        assert abs(r["ratio"] - r["random_ms"] / r["sorted_ms"]) < 1e-9
