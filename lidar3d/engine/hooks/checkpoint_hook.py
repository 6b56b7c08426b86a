"""CheckpointHook: ``epoch_N.pth`` / ``iter_N.pth``, ``latest.pth`` and ``best_<metric>.pth`` in the work dir.

* ``interval``: every N epochs (epoch loop) or N iterations (iteration loop) write ``epoch_N.pth`` or
  ``iter_N.pth`` and point ``latest.pth`` at the same state.
* ``iter_interval``: in an epoch loop, also refresh ``latest.pth`` every N iterations mid-epoch; the
  checkpoint records the position in the epoch so ``--resume`` continues exactly there (a process
  killed mid-epoch loses at most N iterations; one stopped by SIGINT or SIGTERM loses none: it
  writes ``latest.pth`` after the iteration in progress).
* ``save_best``: ``'auto'`` (the evaluator's primary metric), a metric name, or None; ``rule``
  ``'greater'`` or ``'less'``; by default the metric's ``primary_rule`` for its primary value, and for
  other names 'less' when the name contains loss, err, mse or mae, else 'greater'. One best file is kept.
* ``max_keep_ckpts``: keep only the newest N numbered checkpoints (-1: all).

Only rank 0 writes. Every write is atomic (see :mod:`lidar3d.engine.checkpoint`).
"""
from __future__ import annotations

import os
from typing import List, Optional

from ...registry import HOOKS
from ..checkpoint import save_checkpoint
from ...utils.dist import is_main_process
from .hook import Hook


def _link_or_save(runner, src: str, dst: str, state) -> None:
    """Make ``dst`` hold the same checkpoint as ``src``: an atomic hard link, or a second atomic save."""
    tmp = dst + ".linktmp"
    try:
        if os.path.lexists(tmp):
            os.remove(tmp)
        os.link(src, tmp)
        os.replace(tmp, dst)
    except OSError:
        save_checkpoint(state, dst)


@HOOKS.register()
class CheckpointHook(Hook):
    priority = 40

    def __init__(self, interval: int = 1, by_epoch: Optional[bool] = None, iter_interval: Optional[int] = None,
                 save_best: Optional[str] = "auto", rule: Optional[str] = None, max_keep_ckpts: int = -1,
                 save_last: bool = True, out_dir: Optional[str] = None):
        if rule not in (None, "greater", "less"):
            raise ValueError(f"CheckpointHook.rule must be 'greater' or 'less', got {rule!r}")
        self.interval, self.by_epoch, self.iter_interval = interval, by_epoch, iter_interval
        self.save_best, self.rule, self.max_keep = save_best, rule, max_keep_ckpts
        self.save_last, self.out_dir = save_last, out_dir
        self._kept: List[str] = []
        self._last_saved_iter = -1

    def before_run(self, runner) -> None:
        if self.by_epoch is None:
            self.by_epoch = runner.by_epoch
        self.out_dir = self.out_dir or runner.work_dir
        self._last_saved_iter = runner.iter

    # -- writing -------------------------------------------------------------------------------
    def _save(self, runner, name: Optional[str]) -> None:
        """Write ``name`` (if given) and ``latest.pth``; rank 0 only."""
        self._last_saved_iter = runner.iter
        if not is_main_process():
            return
        state = runner.checkpoint_state()
        latest = os.path.join(self.out_dir, "latest.pth")
        if name is None:
            save_checkpoint(state, latest)
            return
        path = os.path.join(self.out_dir, name)
        save_checkpoint(state, path)
        _link_or_save(runner, path, latest, state)
        self._kept.append(path)
        if self.max_keep > 0:
            while len(self._kept) > self.max_keep:
                old = self._kept.pop(0)
                if os.path.exists(old):
                    os.remove(old)

    def after_train_iter(self, runner, batch_idx, batch, outputs) -> None:
        if not self.by_epoch and self.every_n_iters(runner, self.interval):
            self._save(runner, f"iter_{runner.iter}.pth")
        elif self.iter_interval and self.every_n_iters(runner, self.iter_interval):
            self._save(runner, None)

    def after_train_epoch(self, runner) -> None:
        if self.by_epoch and (self.every_n_epochs(runner, self.interval) or runner.epoch == runner.max_epochs):
            self._save(runner, f"epoch_{runner.epoch}.pth")

    def after_run(self, runner) -> None:
        if self.save_last and runner.iter != self._last_saved_iter:
            self._save(runner, f"epoch_{runner.epoch}.pth" if self.by_epoch else f"iter_{runner.iter}.pth")

    def after_interrupt(self, runner) -> None:
        if runner.iter != self._last_saved_iter:
            self._save(runner, None)
        runner.log(f"latest.pth holds iteration {runner.iter} (epoch {runner.epoch + 1}, batch {runner.inner_iter})")

    # -- best ----------------------------------------------------------------------------------
    def after_val(self, runner, metrics) -> None:
        if not self.save_best or not runner.training:
            return
        key = runner.primary_metric if self.save_best == "auto" else self.save_best
        if not key:
            return
        if key not in metrics:
            raise KeyError(f"CheckpointHook.save_best: metric '{key}' is not among the computed metrics "
                           f"{sorted(metrics)}")
        rule = self.rule or runner.metric_rule(key)
        value = float(metrics[key])
        best = runner.best
        better = best.get("value") is None or (value > best["value"] if rule == "greater" else value < best["value"])
        if not better:
            return
        fname = "best_" + key.replace("/", "_").replace(" ", "_") + ".pth"
        runner.best = dict(metric=key, value=value, rule=rule, epoch=runner.epoch, iter=runner.iter, file=fname)
        if is_main_process():
            save_checkpoint(runner.checkpoint_state(), os.path.join(self.out_dir, fname))
