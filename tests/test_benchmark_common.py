"""The shared side-by-side timer alternates the settings in blocks and enters each one's context."""
import contextlib

from _benchmark_args import load

common = load("common")


def test_side_by_side_alternates_blocks_and_switches_each_setting_only_for_its_block():
    calls, state = [], {"off": False}

    @contextlib.contextmanager
    def switched_off():
        state["off"] = True
        try:
            yield
        finally:
            state["off"] = False

    fns = {"on": lambda: calls.append(("on", state["off"])), "off": lambda: calls.append(("off", state["off"]))}
    seconds = common.side_by_side(fns, repeat=3, block=2, contexts={"off": switched_off})
    assert set(seconds) == {"on", "off"} and all(s >= 0 for s in seconds.values())
    blocks = [calls[i][0] for i in range(0, len(calls), 3)]          # 1 untimed + 2 timed calls per block
    assert blocks == ["on", "off", "off", "on", "on", "off"]
    assert all(off == (name == "off") for name, off in calls), "a context holds for its own block only"
    assert not state["off"]
