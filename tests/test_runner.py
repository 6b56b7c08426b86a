"""Runner: training reduces the loss, validation + best checkpoint, iteration loops, NaN handling, hooks."""
import json
import math
import os

import pytest
import torch

import _engine_toys  # noqa: F401  (registers the toy parts)
from _engine_toys import toy_config
from lidar3d.config import Config, ConfigError
from lidar3d.engine import Runner
from lidar3d.engine.checkpoint import load_checkpoint


def read_log(work_dir):
    with open(os.path.join(work_dir, "log.jsonl")) as f:
        return [json.loads(line) for line in f]


def test_training_halves_the_loss(tmp_path):
    runner = Runner.from_cfg(toy_config(tmp_path, train_cfg=dict(by_epoch=True, max_epochs=6, val_interval=6)),
                             device="cpu")
    runner.train()
    train = [r for r in read_log(tmp_path) if r["mode"] == "train"]
    assert train[0]["iter"] == 4 and train[-1]["iter"] == 6 * 8
    assert train[-1]["loss_mse"] < 0.5 * train[0]["loss_mse"]
    for key in ("epoch", "lr", "loss_mse", "loss_l1", "loss", "mean_abs_pred", "time", "data_time"):
        assert key in train[0]
    # 'loss' is the sum of the loss_* terms only (mean_abs_pred is logged, not optimised)
    assert 0 <= train[0]["data_time"] <= train[0]["time"]
    assert train[0]["loss"] == pytest.approx(train[0]["loss_mse"] + train[0]["loss_l1"], rel=1e-5)
    # the merged config is dumped into the work dir and loads back
    assert Config.fromfile(os.path.join(tmp_path, "config.py")).model.type == "ToyMLP"


def test_validation_and_best_checkpoint(tmp_path):
    runner = Runner.from_cfg(toy_config(tmp_path, train_cfg=dict(by_epoch=True, max_epochs=4, val_interval=1)),
                             device="cpu")
    runner.train()
    vals = [r for r in read_log(tmp_path) if r["mode"] == "val"]
    assert [v["epoch"] for v in vals] == [1, 2, 3, 4]
    assert all(v["count"] == 32 for v in vals)  # every validation sample counted once
    best = max(vals, key=lambda v: v["neg_mse"])
    files = sorted(os.listdir(tmp_path))
    assert {"epoch_1.pth", "epoch_4.pth", "latest.pth", "best_neg_mse.pth"} <= set(files)
    ckpt = load_checkpoint(os.path.join(tmp_path, "best_neg_mse.pth"))
    assert ckpt["meta"]["best"]["value"] == pytest.approx(best["neg_mse"])
    assert ckpt["meta"]["epoch"] == best["epoch"]
    # re-evaluating the best checkpoint reproduces its metric
    fresh = Runner.from_cfg(toy_config(tmp_path / "eval"), device="cpu")
    metrics = fresh.test(os.path.join(tmp_path, "best_neg_mse.pth"))
    assert metrics["neg_mse"] == pytest.approx(best["neg_mse"], rel=1e-6)
    latest = load_checkpoint(os.path.join(tmp_path, "latest.pth"))
    assert latest["meta"]["epoch"] == 4 and latest["meta"]["iter"] == 32
    for key in ("state_dict", "optimizer", "scheduler", "rng", "config"):
        assert key in latest
    assert latest["config"]["model"]["type"] == "ToyMLP"


def test_save_best_with_less_rule(tmp_path):
    cfg = toy_config(tmp_path, default_hooks=dict(
        logger=dict(progress_bar=False), checkpoint=dict(type="CheckpointHook", save_best="mse")))
    Runner.from_cfg(cfg, device="cpu").train()
    vals = [r for r in read_log(tmp_path) if r["mode"] == "val"]
    ckpt = load_checkpoint(os.path.join(tmp_path, "best_mse.pth"))
    assert ckpt["meta"]["best"]["rule"] == "less"
    assert ckpt["meta"]["best"]["value"] == pytest.approx(min(v["mse"] for v in vals))


def test_iteration_loop_with_schedule_and_clip(tmp_path):
    cfg = toy_config(tmp_path,
                     train_cfg=dict(by_epoch=False, max_iters=20, val_interval=10),
                     optimizer=dict(type="SGD", lr=0.05, momentum=0.9),
                     scheduler=[dict(type="LinearWarmup", end=5), dict(type="CosineAnnealing", eta_min_ratio=0.1)],
                     grad_clip=dict(max_norm=1.0),
                     default_hooks=dict(logger=dict(interval=1, progress_bar=False),
                                        checkpoint=dict(type="CheckpointHook", interval=10)))
    runner = Runner.from_cfg(cfg, device="cpu")
    runner.train()
    assert runner.iter == 20 and runner.epoch == 2  # 8 batches per epoch: 2 full epochs + 4 batches
    files = set(os.listdir(tmp_path))
    assert {"iter_10.pth", "iter_20.pth", "latest.pth"} <= files
    train = [r for r in read_log(tmp_path) if r["mode"] == "train"]
    assert [r["iter"] for r in train] == list(range(1, 21))
    assert all(r["grad_norm"] >= 0 for r in train)
    lrs = [r["lr"] for r in train]
    assert lrs[0] < lrs[4]  # warm-up
    assert lrs[-2] == pytest.approx(0.05 * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * 18 / 19))), rel=1e-6)
    assert lrs[-1] == pytest.approx(0.05 * 0.1, rel=1e-6)  # the last iteration trains at eta_min
    assert [r["iter"] for r in read_log(tmp_path) if r["mode"] == "val"] == [10, 20]


def test_nan_loss_stops_with_iteration_and_terms(tmp_path):
    cfg = toy_config(tmp_path, train_dataloader=dict(batch_size=8, shuffle=False,
                                                     dataset=dict(type="ToyRegression", num=64, nan_index=20)))
    runner = Runner.from_cfg(cfg, device="cpu")
    with pytest.raises(FloatingPointError) as err:
        runner.train()
    msg = str(err.value)
    assert "iteration 3" in msg and "loss_mse=nan" in msg and "loss_l1=nan" in msg


def test_nan_loss_skip_policy(tmp_path):
    cfg = toy_config(tmp_path, nan_policy="skip",
                     train_dataloader=dict(batch_size=8, shuffle=False,
                                           dataset=dict(type="ToyRegression", num=64, nan_index=20)))
    runner = Runner.from_cfg(cfg, device="cpu")
    runner.train()
    assert all(torch.isfinite(p).all() for p in runner.model.parameters())
    assert runner.iter == 32


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="max_epoch"):
        Runner.from_cfg(toy_config(tmp_path, train_cfg=dict(max_epoch=3)), device="cpu")
    with pytest.raises(ConfigError, match="batchsize"):
        Runner.from_cfg(toy_config(tmp_path, train_dataloader=dict(batchsize=2, dataset=dict(type="ToyRegression"))),
                        device="cpu").train()
    with pytest.raises(ConfigError, match="nan_policy"):
        Runner.from_cfg(toy_config(tmp_path, nan_policy="ignore"), device="cpu")
    with pytest.raises(KeyError, match="Adamm"):
        Runner.from_cfg(toy_config(tmp_path, optimizer=dict(type="Adamm", lr=1e-3)), device="cpu").train()


def test_load_from_and_test_on_checkpoint(tmp_path):
    Runner.from_cfg(toy_config(tmp_path / "a", train_cfg=dict(by_epoch=True, max_epochs=2)), device="cpu").train()
    ckpt = os.path.join(tmp_path, "a", "latest.pth")
    runner = Runner.from_cfg(toy_config(tmp_path / "b", load_from=ckpt,
                                        train_cfg=dict(by_epoch=True, max_epochs=1)), device="cpu")
    runner._setup_training()  # loads the weights
    saved = load_checkpoint(ckpt)["state_dict"]
    for k, v in runner.model.state_dict().items():
        assert torch.equal(v, saved[k])
    assert runner.epoch == 0 and runner.iter == 0  # weights only, not the training state


def test_max_keep_ckpts_and_several_metrics(tmp_path):
    from _engine_toys import ToyMSE

    class Count(ToyMSE):
        primary = "count"

        def compute(self, results):
            return dict(num_samples=float(len(results)))

    cfg = toy_config(tmp_path, val_evaluator=[dict(type="ToyMSE"), Count()],
                     default_hooks=dict(logger=dict(progress_bar=False),
                                        checkpoint=dict(type="CheckpointHook", interval=1, max_keep_ckpts=2)))
    runner = Runner.from_cfg(cfg, device="cpu")
    runner.train()
    files = sorted(f for f in os.listdir(tmp_path) if f.endswith(".pth"))
    assert files == ["best_neg_mse.pth", "epoch_3.pth", "epoch_4.pth", "latest.pth"]
    assert load_checkpoint(os.path.join(tmp_path, "latest.pth"))["meta"]["epoch"] == 4
    assert set(runner.last_metrics) == {"mse", "neg_mse", "count", "num_samples"}
    assert runner.last_metrics["num_samples"] == 32


def test_resume_from_checkpoint_taken_at_the_last_batch_of_an_epoch(tmp_path):
    """A checkpoint saved after an epoch's last batch but before its end-of-epoch hooks: resuming
    runs that epoch's validation and checkpoint and nothing else."""
    from lidar3d.engine.checkpoint import save_checkpoint

    runner = Runner.from_cfg(toy_config(tmp_path / "full"), device="cpu")
    runner.train()
    state = runner.checkpoint_state()
    state["meta"].update(epoch=3, inner_iter=8)  # what an iter_interval save at iteration 32 records
    save_checkpoint(state, os.path.join(tmp_path, "mid.pth"))
    again = Runner.from_cfg(toy_config(tmp_path / "again", resume=os.path.join(tmp_path, "mid.pth")), device="cpu")
    again.train()
    assert (again.epoch, again.iter, again.inner_iter) == (4, 32, 0)
    assert os.path.isfile(os.path.join(tmp_path, "again", "epoch_4.pth"))
    log = read_log(tmp_path / "again")
    assert [r["epoch"] for r in log if r["mode"] == "val"] == [4]
    assert not [r for r in log if r["mode"] == "train"]  # no batch was trained again


def test_optional_tensorboard_and_amp_on_cpu(tmp_path, capsys):
    """tensorboard=True writes event files when tensorboard is installed, else says so and trains on;
    amp=True on a CPU uses bfloat16 only where it measures faster, and says which (never a GradScaler)."""
    cfg = toy_config(tmp_path, amp=True, train_cfg=dict(by_epoch=True, max_epochs=1),
                     default_hooks=dict(logger=dict(progress_bar=False, tensorboard=True)))
    runner = Runner.from_cfg(cfg, device="cpu")
    runner.train()
    out = capsys.readouterr().out
    assert ("bfloat16 is not faster on this CPU" in out or "bfloat16 autocast on the CPU" in out)
    assert runner.scaler is None
    try:
        import torch.utils.tensorboard  # noqa: F401
        assert os.listdir(os.path.join(tmp_path, "tensorboard"))
    except ImportError:
        assert "tensorboard is not installed" in out
    assert read_log(tmp_path)[-1]["mode"] == "val"
