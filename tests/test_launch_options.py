"""--launcher, --threads, --amp and the oversubscription note of tools/train.py and tools/test.py."""
import argparse
import types

import pytest
import torch

import _engine_toys  # noqa: F401
from _engine_toys import toy_config
from lidar3d.engine import Runner
from lidar3d.engine.launch import add_launch_arguments, apply_launch_arguments, oversubscription_note


def _args(*argv):
    p = argparse.ArgumentParser()
    add_launch_arguments(p)
    return p.parse_args(list(argv))


def test_launcher_pytorch_needs_torchrun(monkeypatch):
    monkeypatch.delenv("WORLD_SIZE", raising=False)
    with pytest.raises(SystemExit, match="start the tool with torchrun"):
        apply_launch_arguments(_args("--launcher", "pytorch"), types.SimpleNamespace())
    monkeypatch.setenv("WORLD_SIZE", "2")
    apply_launch_arguments(_args("--launcher", "pytorch", "--threads", "1"), types.SimpleNamespace())


def test_threads_and_amp_reach_torch_and_the_config(monkeypatch):
    monkeypatch.delenv("WORLD_SIZE", raising=False)
    before = torch.get_num_threads()
    cfg = types.SimpleNamespace()
    try:
        apply_launch_arguments(_args("--threads", "1", "--amp"), cfg)
        assert torch.get_num_threads() == 1 and cfg.amp is True
    finally:
        torch.set_num_threads(before)
    with pytest.raises(SystemExit, match="at least 1"):
        apply_launch_arguments(_args("--threads", "0"), cfg)


def test_oversubscription_note():
    assert "--threads" in oversubscription_note(threads=2, load=3.0, cores=2)
    assert oversubscription_note(threads=2, load=0.1, cores=2) == ""
    assert oversubscription_note(threads=1, load=8.0, cores=2) == ""


def test_amp_on_cpu_measures_and_says_what_it_does(tmp_path, capsys):
    cfg = toy_config(tmp_path, train_cfg=dict(by_epoch=True, max_epochs=1))
    cfg["amp"] = True
    runner = Runner.from_cfg(cfg, device="cpu")
    out = capsys.readouterr().out
    if runner.amp:
        assert runner.amp_dtype == torch.bfloat16 and "bfloat16 autocast on the CPU" in out
    else:
        assert "bfloat16 is not faster on this CPU" in out and "stays float32" in out
    runner.train()
