"""Checkpoints: atomic save (a failure keeps the previous file loadable), safe loading, RNG state round trip."""
import io
import os
import pickle
import random

import numpy as np
import pytest
import torch

from lidar3d.engine import checkpoint as ckpt_mod
from lidar3d.engine.checkpoint import load_checkpoint, plain, save_checkpoint
from lidar3d.engine.seeding import get_rng_state, set_rng_state


def test_failure_during_save_keeps_previous_latest(tmp_path, monkeypatch):
    path = str(tmp_path / "latest.pth")
    save_checkpoint(dict(meta=dict(iter=1), w=torch.ones(3)), path)

    real_save = torch.save

    def broken_save(obj, f, *a, **k):
        real_save(obj, f, *a, **k)
        f.write(b"half-written")
        raise OSError("disk full")

    monkeypatch.setattr(ckpt_mod.torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(dict(meta=dict(iter=2), w=torch.zeros(3)), path)
    monkeypatch.undo()

    state = load_checkpoint(path)
    assert state["meta"]["iter"] == 1 and torch.equal(state["w"], torch.ones(3))
    assert os.listdir(tmp_path) == ["latest.pth"]  # no temporary file left behind


def test_failure_during_rename_keeps_previous_latest(tmp_path, monkeypatch):
    path = str(tmp_path / "latest.pth")
    save_checkpoint(dict(meta=dict(iter=1)), path)

    def broken_replace(src, dst):
        raise OSError("rename failed")

    monkeypatch.setattr(ckpt_mod.os, "replace", broken_replace)
    with pytest.raises(OSError):
        save_checkpoint(dict(meta=dict(iter=2)), path)
    monkeypatch.undo()
    assert load_checkpoint(path)["meta"]["iter"] == 1
    assert os.listdir(tmp_path) == ["latest.pth"]


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_loading_refuses_arbitrary_pickles(tmp_path):
    path = str(tmp_path / "evil.pth")
    torch.save({"x": _Evil()}, path)
    with pytest.raises(RuntimeError, match="cannot load checkpoint"):
        load_checkpoint(path)


def test_truncated_and_missing_files_give_clear_errors(tmp_path):
    path = str(tmp_path / "c.pth")
    save_checkpoint(dict(w=torch.randn(100)), path)
    with open(path, "rb") as f:
        data = f.read()
    with open(path, "wb") as f:
        f.write(data[: len(data) // 2])
    with pytest.raises(RuntimeError, match="c.pth"):
        load_checkpoint(path)
    with pytest.raises(FileNotFoundError, match="nope.pth"):
        load_checkpoint(str(tmp_path / "nope.pth"))


def test_plain_makes_configs_weights_only_loadable(tmp_path):
    cfg = dict(a=(1, 2), b=[dict(type="X", f=np.float32(1.5))], c=None, d=object())
    out = plain(cfg)
    buf = io.BytesIO()
    torch.save(out, buf)
    buf.seek(0)
    back = torch.load(buf, weights_only=True)
    assert back["a"] == [1, 2] and back["b"][0]["type"] == "X" and back["c"] is None
    assert isinstance(back["d"], str)


def test_rng_state_round_trip_through_weights_only_checkpoint(tmp_path):
    random.seed(1)
    np.random.seed(2)
    torch.manual_seed(3)
    np.random.randn()  # leave a cached gaussian around as well
    path = str(tmp_path / "rng.pth")
    save_checkpoint(dict(rng=get_rng_state()), path)
    expected = (random.random(), np.random.randn(3), torch.rand(3))
    random.seed(99)
    np.random.seed(99)
    torch.manual_seed(99)
    set_rng_state(load_checkpoint(path)["rng"])
    got = (random.random(), np.random.randn(3), torch.rand(3))
    assert expected[0] == got[0]
    assert np.array_equal(expected[1], got[1])
    assert torch.equal(expected[2], got[2])
    assert pickle.dumps(expected[0]) == pickle.dumps(got[0])
