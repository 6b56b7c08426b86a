"""Tiny parts for the engine tests: a noisy linear-regression dataset, an MLP, an MSE metric, hooks.

Registered with ``force=True`` so importing this module twice (in-process and via ``custom_imports``
in a subprocess) is harmless. Subprocesses find it through ``PYTHONPATH=tests``.
"""
import os
import signal

import numpy as np
import torch
from torch import nn

from lidar3d.datasets.base import BaseDataset
from lidar3d.engine.hooks import Hook
from lidar3d.evaluation.base import BaseMetric
from lidar3d.registry import DATASETS, HOOKS, METRICS, MODELS, TRANSFORMS

WEIGHTS = np.array([1.0, -2.0, 0.5, 3.0], np.float32)


@DATASETS.register(force=True)
class ToyRegression(BaseDataset):
    """``x float32 [4]`` ~ N(0, 1) and ``y float32 [1] = x . w``; ``nan_index`` puts a NaN target at that index."""

    def __init__(self, num=64, data_seed=0, nan_index=None, pipeline=None, test_mode=False):
        super().__init__(pipeline, test_mode)
        rng = np.random.RandomState(data_seed)
        self.x = rng.randn(num, 4).astype(np.float32)
        self.y = (self.x @ WEIGHTS)[:, None].astype(np.float32)
        if nan_index is not None:
            self.y[nan_index] = np.nan

    def __len__(self):
        return len(self.x)

    def get_sample(self, index):
        return dict(x=self.x[index].copy(), y=self.y[index].copy())


@TRANSFORMS.register(force=True)
class ToyJitter:
    """Random augmentation (global numpy RNG): adds N(0, sigma) to the inputs."""

    def __init__(self, sigma=0.05):
        self.sigma = sigma

    def __call__(self, sample):
        sample["x"] = sample["x"] + np.random.normal(0, self.sigma, sample["x"].shape).astype(np.float32)
        return sample


@MODELS.register(force=True)
class ToyMLP(nn.Module):
    """4 -> hidden -> 1 MLP with optional dropout; two loss terms (MSE and a weighted L1)."""

    def __init__(self, hidden=16, dropout=0.0):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(4, hidden), nn.ReLU(), nn.Dropout(dropout), nn.Linear(hidden, 1))

    def forward(self, x):
        return self.net(x)

    def loss(self, batch):
        err = self.net(batch["x"]) - batch["y"]
        return dict(loss_mse=err.pow(2).mean(), loss_l1=0.1 * err.abs().mean(), mean_abs_pred=err.detach().abs().mean())

    def predict(self, batch):
        return [dict(y=p) for p in self.net(batch["x"]).detach().cpu()]


@METRICS.register(force=True)
class ToyMSE(BaseMetric):
    primary = "neg_mse"

    def process(self, predictions, batch):
        for p, y in zip(predictions, batch["y"]):
            self.results.append(float((p["y"] - y.cpu()).pow(2).sum()))

    def compute(self, results):
        mse = float(np.mean(results))
        return dict(mse=mse, neg_mse=-mse, count=float(len(results)))


@HOOKS.register(force=True)
class KillAtIter(Hook):
    """SIGKILL this process right after iteration ``at_iter`` (simulates a crash mid-epoch)."""

    priority = 55  # after the checkpoint hook

    def __init__(self, at_iter):
        self.at_iter = at_iter

    def after_train_iter(self, runner, batch_idx, batch, outputs):
        if runner.iter == self.at_iter:
            os.kill(os.getpid(), signal.SIGKILL)


@HOOKS.register(force=True)
class SignalAtIter(Hook):
    """Send ``signame`` right after iteration ``at_iter`` (``group``: to the whole process group, workers too,
    as Ctrl-C in a terminal does), ``times`` times in a row."""

    priority = 55

    def __init__(self, at_iter, signame="SIGTERM", group=False, times=1):
        self.at_iter, self.sig, self.group, self.times = at_iter, getattr(signal, signame), group, times

    def after_train_iter(self, runner, batch_idx, batch, outputs):
        if runner.iter == self.at_iter:
            for _ in range(self.times):
                if self.group:
                    os.killpg(os.getpgid(0), self.sig)
                else:
                    os.kill(os.getpid(), self.sig)


@HOOKS.register(force=True)
class DumpWeights(Hook):
    """At the end, every rank writes its model weights to ``out_dir/rank{R}.pt``."""

    def __init__(self, out_dir):
        self.out_dir = out_dir

    def after_run(self, runner):
        os.makedirs(self.out_dir, exist_ok=True)
        state = {k: v.detach().cpu() for k, v in runner.model.state_dict().items()}
        torch.save(state, os.path.join(self.out_dir, f"rank{runner.rank}.pt"))


def toy_config(work_dir, **overrides):
    """A complete runner config (plain dict) for the toy parts; ``overrides`` replace top-level keys."""
    cfg = dict(
        custom_imports=dict(imports=["_engine_toys"]),
        model=dict(type="ToyMLP", hidden=16),
        train_dataloader=dict(batch_size=8, num_workers=0, shuffle=True,
                              dataset=dict(type="ToyRegression", num=64)),
        val_dataloader=dict(batch_size=16, dataset=dict(type="ToyRegression", num=32, data_seed=1)),
        val_evaluator=dict(type="ToyMSE"),
        optimizer=dict(type="Adam", lr=1e-2),
        scheduler=None,
        train_cfg=dict(by_epoch=True, max_epochs=4, val_interval=1),
        default_hooks=dict(logger=dict(type="LoggerHook", interval=4, progress_bar=False),
                           checkpoint=dict(type="CheckpointHook", interval=1, save_best="auto")),
        custom_hooks=[],
        seed=0,
        work_dir=str(work_dir),
    )
    cfg.update(overrides)
    return cfg
