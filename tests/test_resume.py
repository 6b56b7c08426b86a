"""Resume: a training process SIGKILLed mid-epoch, resumed with --resume, ends bit-identical to an
uninterrupted run (same seed), including dropout, random augmentation, Adam state and the LR schedule.
A process stopped by SIGTERM or Ctrl-C saves the iteration it was on and resumes from there."""
import os
import signal
import subprocess
import sys

import pytest
import torch

from _engine_toys import toy_config
from lidar3d.config import Config
from lidar3d.engine.checkpoint import load_checkpoint

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _train(cfg_dict, path, *extra):
    Config(cfg_dict).dump(str(path))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "tests"), REPO]), OMP_NUM_THREADS="1")
    # A session of its own, so that a signal sent to the process group reaches this run only, and
    # SIGINT as in a terminal even where the tests run as a background job (which ignores it).
    return subprocess.run([sys.executable, os.path.join(REPO, "tools", "train.py"), str(path), "--device", "cpu",
                           *extra], env=env, capture_output=True, text=True, timeout=120, start_new_session=True,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _cfg(work_dir, num_workers, kill_at=None, signal_hook=None):
    return toy_config(
        work_dir,
        model=dict(type="ToyMLP", hidden=16, dropout=0.2),
        train_dataloader=dict(batch_size=8, num_workers=num_workers, persistent_workers=num_workers > 0, shuffle=True,
                              dataset=dict(type="ToyRegression", num=64, pipeline=[dict(type="ToyJitter")])),
        optimizer=dict(type="Adam", lr=1e-2),
        scheduler=dict(type="OneCycleLR"),
        train_cfg=dict(by_epoch=True, max_epochs=3, val_interval=1),
        default_hooks=dict(logger=dict(type="LoggerHook", interval=4, progress_bar=False),
                           checkpoint=dict(type="CheckpointHook", interval=1, iter_interval=3)),
        custom_hooks=([] if kill_at is None else [dict(type="KillAtIter", at_iter=kill_at)])
        + ([] if signal_hook is None else [dict(type="SignalAtIter", **signal_hook)]),
        seed=7)


def test_sigkill_mid_epoch_then_resume_matches_uninterrupted(tmp_path):
    full = _train(_cfg(tmp_path / "full", num_workers=0), tmp_path / "full.py")
    assert full.returncode == 0, full.stderr

    # 8 batches per epoch; killed after iteration 14 (epoch 2, batch 6); latest.pth is from iteration 12.
    # The interrupted run loads with 2 persistent worker processes: augmentation must not depend on
    # who loads a sample, and the epoch must reach the workers.
    killed = _train(_cfg(tmp_path / "run", num_workers=2, kill_at=14), tmp_path / "killed.py")
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    latest = load_checkpoint(os.path.join(tmp_path, "run", "latest.pth"))
    assert (latest["meta"]["epoch"], latest["meta"]["iter"], latest["meta"]["inner_iter"]) == (1, 12, 4)

    _resume_and_compare(tmp_path / "full", tmp_path / "run", tmp_path / "resume.py")


def _resume_and_compare(full_dir, run_dir, cfg_path):
    resumed = _train(_cfg(run_dir, num_workers=2), cfg_path, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed from" in resumed.stdout + resumed.stderr

    a = load_checkpoint(os.path.join(full_dir, "epoch_3.pth"))
    b = load_checkpoint(os.path.join(run_dir, "epoch_3.pth"))
    assert a["meta"]["iter"] == b["meta"]["iter"] == 24
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k
    for sa, sb in zip(a["optimizer"]["state"].values(), b["optimizer"]["state"].values()):
        assert torch.equal(sa["exp_avg"], sb["exp_avg"]) and torch.equal(sa["exp_avg_sq"], sb["exp_avg_sq"])
    assert a["optimizer"]["param_groups"][0]["lr"] == b["optimizer"]["param_groups"][0]["lr"]
    assert a["meta"]["best"]["value"] == b["meta"]["best"]["value"]


@pytest.mark.parametrize("signame,group,stop_at,expected", [
    ("SIGTERM", False, 14, (1, 14, 6)),   # `kill PID`, mid-epoch: nothing lost (latest.pth was from 12)
    ("SIGINT", True, 16, (1, 16, 8)),     # Ctrl-C reaches the loader workers too; last batch of epoch 2,
])                                        # whose validation then runs on resume
def test_stop_signal_saves_the_current_iteration_then_resume_matches(tmp_path, signame, group, stop_at, expected):
    full = _train(_cfg(tmp_path / "full", num_workers=0), tmp_path / "full.py")
    assert full.returncode == 0, full.stderr

    hook = dict(at_iter=stop_at, signame=signame, group=group)
    stopped = _train(_cfg(tmp_path / "run", num_workers=2, signal_hook=hook), tmp_path / "stopped.py")
    assert stopped.returncode == 128 + getattr(signal, signame), stopped.stderr
    assert f"stopped by {signame} after iteration {stop_at}" in stopped.stdout + stopped.stderr
    assert "Traceback" not in stopped.stderr
    latest = load_checkpoint(os.path.join(tmp_path, "run", "latest.pth"))
    assert (latest["meta"]["epoch"], latest["meta"]["iter"], latest["meta"]["inner_iter"]) == expected
    assert not os.path.exists(os.path.join(tmp_path, "run", "epoch_2.pth"))  # epoch 2 was not finished

    _resume_and_compare(tmp_path / "full", tmp_path / "run", tmp_path / "resume.py")


def test_second_stop_signal_ends_the_run_at_once(tmp_path):
    hook = dict(at_iter=14, signame="SIGTERM", times=2)
    stopped = _train(_cfg(tmp_path / "run", num_workers=0, signal_hook=hook), tmp_path / "stopped.py")
    assert stopped.returncode == -signal.SIGTERM, stopped.stderr
    latest = load_checkpoint(os.path.join(tmp_path, "run", "latest.pth"))
    assert latest["meta"]["iter"] == 12  # the periodic one; no clean stop took place
