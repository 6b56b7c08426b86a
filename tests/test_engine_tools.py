"""tools/train.py and tools/test.py as a user runs them: --cfg-options, --seed, --out, unknown keys.

The tools' ``main(argv)`` run in-process here (subprocess runs are covered by the resume and
distributed tests)."""
import importlib.util
import json
import os

import pytest

from _engine_toys import toy_config
from lidar3d.config import Config, ConfigError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _tool(name):
    spec = importlib.util.spec_from_file_location(f"_tool_{name}", os.path.join(REPO, "tools", f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def test_train_then_test_with_overrides(tmp_path, capsys):
    Config(toy_config(tmp_path / "unused")).dump(str(tmp_path / "toy.py"))
    work = tmp_path / "work"
    _tool("train")([str(tmp_path / "toy.py"), "--work-dir", str(work), "--device", "cpu", "--seed", "3",
                    "--cfg-options", "train_cfg.max_epochs=2", "optimizer.lr=0.02"])
    dumped = Config.fromfile(str(work / "toy.py"))
    assert dumped.train_cfg.max_epochs == 2 and dumped.optimizer.lr == 0.02 and dumped.seed == 3
    assert sorted(f for f in os.listdir(work) if f.startswith("epoch_")) == ["epoch_1.pth", "epoch_2.pth"]

    capsys.readouterr()
    out = tmp_path / "metrics.json"
    _tool("test")([str(tmp_path / "toy.py"), str(work / "best_neg_mse.pth"), "--out", str(out), "--device", "cpu",
                   "--cfg-options", "val_dataloader.batch_size=5"])
    printed = capsys.readouterr().out
    metrics = json.loads(out.read_text())
    assert json.loads(printed[printed.index("{"):]) == metrics
    with open(work / "log.jsonl") as f:
        best = max((r for r in map(json.loads, f) if r["mode"] == "val"), key=lambda r: r["neg_mse"])
    assert abs(metrics["neg_mse"] - best["neg_mse"]) < 1e-6 and metrics["count"] == 32


def test_unknown_override_is_an_error_naming_the_key(tmp_path):
    Config(toy_config(tmp_path)).dump(str(tmp_path / "toy.py"))
    with pytest.raises(ConfigError, match=r"optimizer\.lrr.*did you mean \['lr'\]"):
        _tool("train")([str(tmp_path / "toy.py"), "--device", "cpu", "--cfg-options", "optimizer.lrr=0.1"])


def test_fuse_conv_bn_flag_loads_the_checkpoint_first(tmp_path, capsys):
    """``tools/test.py --fuse-conv-bn`` loads the weights, folds, then evaluates: the same metrics."""
    Config(toy_config(tmp_path / "unused")).dump(str(tmp_path / "toy.py"))
    work = tmp_path / "work"
    _tool("train")([str(tmp_path / "toy.py"), "--work-dir", str(work), "--device", "cpu",
                    "--cfg-options", "train_cfg.max_epochs=1"])
    ckpt = str(work / "epoch_1.pth")
    plain = _tool("test")([str(tmp_path / "toy.py"), ckpt, "--device", "cpu"])
    capsys.readouterr()
    folded = _tool("test")([str(tmp_path / "toy.py"), ckpt, "--device", "cpu", "--fuse-conv-bn"])
    assert "--fuse-conv-bn: folded 0 conv + BatchNorm pairs" in capsys.readouterr().err
    assert folded == plain
