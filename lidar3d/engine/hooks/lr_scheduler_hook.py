"""LRSchedulerHook: sets the learning rate (and momentum) for each iteration from the runner's schedule."""
from __future__ import annotations

from ...registry import HOOKS
from .hook import Hook


@HOOKS.register()
class LRSchedulerHook(Hook):
    priority = 10

    def before_train_iter(self, runner, batch_idx, batch) -> None:
        if runner.param_scheduler is not None:
            runner.param_scheduler.step(runner.iter)
