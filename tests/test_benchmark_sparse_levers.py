"""The lever benchmark times every lever on and off and restores the settings it switched."""
import pytest

from _benchmark_args import load, parse

sparse_levers = load("sparse_levers")


def test_every_lever_is_timed_on_and_off_and_restored():
    from lidar3d.sparse import conv_function, kernel_map

    before = (conv_function.chunk_pairs, kernel_map.EAGER_TILE_MIN_OFFSETS)
    args = parse(sparse_levers, ["--depth", "14", "--inputs", "10:3000", "--repeat", "1", "--block", "1",
                                 "--device", "cpu"])
    rows = sparse_levers.run(args)["rows"]
    assert [(r["lever"], r["case"]) for r in rows] == [
        (lever, case) for case in ("eval", "train") for lever in ("chunk budget", "eager tiling")]
    for r in rows:
        assert r["on_ms"] > 0 and r["off_ms"] > 0 and abs(r["ratio"] - r["on_ms"] / r["off_ms"]) < 1e-9
    assert (conv_function.chunk_pairs, kernel_map.EAGER_TILE_MIN_OFFSETS) == before


def test_lever_off_switches_the_setting_and_refuses_unknown_names():
    from lidar3d.sparse import kernel_map

    saved = kernel_map.EAGER_TILE_MIN_OFFSETS
    with sparse_levers.lever_off("eager tiling"):
        assert kernel_map.EAGER_TILE_MIN_OFFSETS > 10 ** 6
    assert kernel_map.EAGER_TILE_MIN_OFFSETS == saved
    with pytest.raises(KeyError, match="unknown lever"):
        with sparse_levers.lever_off("turbo"):
            pass
