"""PreciseBNHook: exact BN statistics from training samples before each validation and at the end."""
from __future__ import annotations

import random
from typing import Optional

import numpy as np
import torch

from ...registry import HOOKS
from ..precise_bn import precise_bn
from .eval_hook import EvalHook


@HOOKS.register()
class PreciseBNHook(EvalHook):
    """Recompute BN running stats over ``num_samples`` training samples (evenly spaced indices of the
    training dataset, batches of ``batch_size``, default the training batch size) on EvalHook's schedule
    (``interval``, ``begin``; also without a validation set), before validation and checkpointing so
    both see the recalibrated model. Random states (python, numpy, torch) are restored afterwards, so
    the training itself is unchanged. Use it with small BN momenta and short schedules::

        custom_hooks = [dict(type='PreciseBNHook', num_samples=64)]
    """

    priority = 25          # before EvalHook (30) and CheckpointHook (40)

    def __init__(self, num_samples: int = 64, batch_size: Optional[int] = None, interval: Optional[int] = None,
                 begin: int = 0):
        super().__init__(interval, begin)
        if num_samples < 1:
            raise ValueError(f"PreciseBNHook: num_samples must be >= 1, got {num_samples}")
        self.num_samples = int(num_samples)
        self.batch_size = batch_size
        self.num_layers = 0

    def _should_run(self, runner) -> bool:
        return True

    def _run(self, runner) -> None:
        loader = runner.train_dataloader
        dataset = loader.dataset
        n = min(self.num_samples, len(dataset))
        index = np.linspace(0, len(dataset) - 1, n).round().astype(int)
        size = int(self.batch_size or loader.batch_size or 1)
        model = runner.raw_model
        samples = [dataset[int(i)] for i in index]
        py_state, np_state = random.getstate(), np.random.get_state()
        devices = [runner.device] if runner.device.type == "cuda" else []
        with torch.random.fork_rng(devices=devices):
            try:
                self.num_layers = precise_bn(model, samples, size, forward=model.loss, device=runner.device)
            finally:
                random.setstate(py_state)
                np.random.set_state(np_state)
        if self.num_layers:
            runner.log(f"precise BN: {self.num_layers} BN layers recomputed on {n} training samples")
