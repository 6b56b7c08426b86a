"""LoggerHook: progress on the console, ``work_dir/log.jsonl`` and ``work_dir/log.txt``; optional TensorBoard.

The console shows a tqdm bar on a terminal and one plain line every 30 s when the output is redirected
(:mod:`lidar3d.utils.progress`). ``log.txt`` gets the same records as readable lines, next to every
message of the run (``Runner.log``).

Every ``interval`` iterations one JSON object is appended to ``log.jsonl``:
``{"mode": "train", "epoch", "iter", "lr", <each loss term>, "time", "data_time"}`` where loss terms
and times are means over the iterations since the previous line (``time``: seconds per iteration,
``data_time``: the part of it spent waiting for the batch).
Each validation appends ``{"mode": "val", "epoch", "iter", <each metric>}``. Rank 0 only.
"""
from __future__ import annotations

import math
import os
import time
from collections import defaultdict
from typing import Dict, Optional

from ...registry import HOOKS
from ...utils.dist import is_main_process
from ...utils.progress import Progress
from .hook import Hook
from ...utils import strict_json


@HOOKS.register()
class LoggerHook(Hook):
    priority = 60

    def __init__(self, interval: int = 10, progress_bar: bool = True, tensorboard: bool = False,
                 filename: str = "log.jsonl"):
        self.interval, self.progress_bar, self.tensorboard, self.filename = interval, progress_bar, tensorboard, filename
        self._sums: Dict[str, float] = defaultdict(float)
        self._count = 0
        self._bar = None
        self._writer = None
        self._tick: Optional[float] = None
        self.path: Optional[str] = None

    def before_run(self, runner) -> None:
        if not is_main_process():
            return
        os.makedirs(runner.work_dir, exist_ok=True)
        self.path = os.path.join(runner.work_dir, self.filename)
        if self.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
                self._writer = SummaryWriter(os.path.join(runner.work_dir, "tensorboard"))
            except ImportError:
                runner.log("tensorboard is not installed; LoggerHook(tensorboard=True) logs to log.jsonl only")
        if self.progress_bar and not runner.by_epoch:
            self._bar = Progress(runner.max_iters, "train", initial=runner.iter)

    def before_train_epoch(self, runner) -> None:
        self._tick = time.perf_counter()
        if is_main_process() and self.progress_bar and runner.by_epoch:
            self._bar = Progress(runner.iters_per_epoch, f"epoch {runner.epoch + 1}/{runner.max_epochs}",
                                 initial=runner.inner_iter)

    def before_train_iter(self, runner, batch_idx, batch) -> None:
        if self._tick is not None:  # time spent waiting for this batch
            self._sums["data_time"] += time.perf_counter() - self._tick

    def after_train_iter(self, runner, batch_idx, batch, outputs) -> None:
        now = time.perf_counter()
        if self._tick is not None:
            self._sums["time"] += now - self._tick
        self._tick = now
        for k, v in outputs.items():
            self._sums[k] += v
        self._count += 1
        if not is_main_process():
            return
        if self._bar is not None:
            self._bar.update(1, {k: f"{v:.4g}" for k, v in outputs.items() if k.startswith("loss")})
        if self.every_n_iters(runner, self.interval) or runner.iter == runner.max_iters:
            self._flush(runner)
        if runner.by_epoch and self._bar is not None and runner.inner_iter >= runner.iters_per_epoch:
            self._bar.close()  # before validation prints below it
            self._bar = None

    def _flush(self, runner) -> None:
        if not self._count:
            return
        record = dict(mode="train", epoch=runner.epoch_number, iter=runner.iter,
                      lr=runner.current_lr())
        for k, v in self._sums.items():
            record[k] = v / self._count
        self._sums.clear()
        self._count = 0
        self._write(record)
        total = f"/{runner.max_iters}" if not runner.by_epoch else ""
        terms = " ".join(f"{k}={v:.4g}" for k, v in record.items() if k not in ("mode", "epoch", "iter", "lr")
                         and isinstance(v, float))
        runner.log(f"train epoch {record['epoch']} iter {record['iter']}{total} lr={record['lr']:.3g} {terms}",
                   console=False)
        if self._writer is not None:
            for k, v in record.items():
                if k not in ("mode", "epoch", "iter") and isinstance(v, float) and math.isfinite(v):
                    self._writer.add_scalar(f"train/{k}", v, runner.iter)

    def _write(self, record) -> None:
        with open(self.path, "a") as f:
            f.write(strict_json.dumps(record) + "\n")

    def after_train_epoch(self, runner) -> None:
        if is_main_process() and self._bar is not None and runner.by_epoch:
            self._bar.close()
            self._bar = None

    def after_val(self, runner, metrics) -> None:
        if not is_main_process() or self.path is None:
            return
        record = dict(mode="val", epoch=runner.epoch_number, iter=runner.iter, **{k: float(v) for k, v in metrics.items()})
        missing = strict_json.non_finite_keys(record)
        if missing:
            runner.log(f"{', '.join(missing)}: not a number (nothing to measure, e.g. a class without ground "
                       f"truth); written as null in {self.filename}")
        self._write(record)
        text = ", ".join(f"{k}={v:.4f}" for k, v in metrics.items())
        runner.log(f"val @ epoch {runner.epoch_number} iter {runner.iter}: {text}")
        if self._writer is not None:
            for k, v in metrics.items():
                self._writer.add_scalar(f"val/{k}", float(v), runner.iter)

    def after_run(self, runner) -> None:
        if is_main_process():
            self._flush(runner)
            if self._bar is not None:
                self._bar.close()
                self._bar = None
            if self._writer is not None:
                self._writer.close()

    after_interrupt = after_run
