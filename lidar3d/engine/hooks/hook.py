"""Hook: a training-loop callback with a priority (lower runs first).

Default priorities: LRSchedulerHook 10, EvalHook 30, CheckpointHook 40, custom hooks 50,
LoggerHook 60, so within one event the LR is set first, validation runs before checkpointing (best
checkpoints see fresh metrics) and logging comes last. Counters on the runner at each event:
``runner.iter`` (iterations done, including the current one in ``after_train_iter``),
``runner.epoch`` (epochs done; the current epoch's index during the epoch), ``runner.inner_iter``
(batches done in this epoch). A run stopped by SIGINT / SIGTERM gets ``after_interrupt`` in place
of ``after_run``, between two iterations.
"""
from __future__ import annotations

from typing import Any, Dict


class Hook:
    priority: int = 50

    def before_run(self, runner) -> None: ...

    def before_train_epoch(self, runner) -> None: ...

    def before_train_iter(self, runner, batch_idx: int, batch: Dict[str, Any]) -> None: ...

    def after_train_iter(self, runner, batch_idx: int, batch: Dict[str, Any], outputs: Dict[str, float]) -> None: ...

    def after_train_epoch(self, runner) -> None: ...

    def after_val(self, runner, metrics: Dict[str, float]) -> None: ...

    def after_run(self, runner) -> None: ...

    def after_interrupt(self, runner) -> None:
        """A stop signal ended training between iterations (instead of ``after_run``): save what must not be lost."""

    def every_n_iters(self, runner, n: int) -> bool:
        return n > 0 and runner.iter % n == 0

    def every_n_epochs(self, runner, n: int) -> bool:
        return n > 0 and runner.epoch % n == 0
