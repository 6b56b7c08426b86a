"""The malloc benchmark trains a config both ways (glibc defaults and tuned) and tabulates them."""
from _benchmark_args import load, parse

malloc = load("malloc")


def test_both_settings_train_and_are_compared():
    args = parse(malloc, ["--configs", "configs/demo/drow_sim2d_tiny.py", "--iters", "4", "--window", "2",
                          "--repeats", "1"])
    (row,) = malloc.run(args)["rows"]
    assert row["config"] == "drow_sim2d_tiny.py"
    assert row["default s/iter"] > 0 and row["tuned s/iter"] > 0
    assert row["ratio"] == round(row["tuned s/iter"] / row["default s/iter"], 3)
    assert row["default sys s/iter"] >= 0 and row["tuned sys s/iter"] >= 0
