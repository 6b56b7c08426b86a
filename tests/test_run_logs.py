"""What a run tells its user: log.txt beside log.jsonl, plain progress lines when output is a file,
a clear message when resuming a finished run."""
import io
import os

import _engine_toys  # noqa: F401  (registers the toy parts)
from _engine_toys import toy_config
from lidar3d.engine import Runner
from lidar3d.utils.progress import Progress, track


def test_log_txt_holds_messages_training_lines_and_validation(tmp_path):
    runner = Runner.from_cfg(toy_config(tmp_path, train_cfg=dict(by_epoch=True, max_epochs=2, val_interval=1)),
                             device="cpu")
    runner.train()
    text = (tmp_path / "log.txt").read_text()
    assert "train epoch 1 iter 4" in text and "loss_mse=" in text
    assert "val @ epoch 2" in text
    assert all(line[:4].isdigit() for line in text.splitlines())     # every line time-stamped


def test_finished_run_says_so_when_resumed(tmp_path, capsys):
    cfg = toy_config(tmp_path, train_cfg=dict(by_epoch=True, max_epochs=1, val_interval=1))
    Runner.from_cfg(cfg, device="cpu").train()
    cfg["resume"] = True
    Runner.from_cfg(cfg, device="cpu").train()
    out = capsys.readouterr().out
    assert "already finished (epoch 1 of 1); nothing to train (raise train_cfg.max_epochs to continue it)" in out


def test_progress_writes_plain_lines_to_a_file():
    stream = io.StringIO()                                      # not a terminal
    p = Progress(4, "val", every_s=0.0, stream=stream)
    for _ in range(4):
        p.update(1, {"loss": "0.5"})
    p.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 4 and "\r" not in stream.getvalue()
    assert lines[1].startswith("val: 2/4 (50%)") and "it/s" in lines[1] and lines[1].endswith("loss=0.5")
    assert "left" in lines[1] and "left" not in lines[-1]
    assert list(track(range(3), "x", enabled=False)) == [0, 1, 2]
