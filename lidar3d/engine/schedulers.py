"""Learning-rate schedules (SCHEDULERS registry) as pure functions of the training iteration.

Each schedule gives a factor of the optimizer's base LR at every iteration; a list of schedules
multiplies its factors, so ``[dict(type='LinearWarmup', end=500), dict(type='CosineAnnealing')]`` is
warm-up followed by cosine decay. ``begin``/``end`` (and ``milestones``) are in epochs when the loop
is epoch-based (``by_epoch=True``, the default then) and in iterations otherwise; they are converted
to iterations and the LR is updated every iteration. A schedule reaches its final value at iteration
``end``; ``end`` defaults to the last training iteration, so a decay "to final_lr" trains its last
step at exactly that LR.

Being functions of the iteration, schedules need no state beyond it: resuming sets the iteration
and the LR follows exactly.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence

import torch

from ..registry import SCHEDULERS, build


class LRSchedule:
    """Base: ``factor(it)`` for iterations inside ``[begin, end]``; outside, the value at the nearer edge."""

    def __init__(self, begin: float = 0, end: Optional[float] = None, by_epoch: Optional[bool] = None,
                 *, total_iters: int, iters_per_epoch: int, loop_by_epoch: bool):
        self.by_epoch = loop_by_epoch if by_epoch is None else by_epoch
        self.scale = iters_per_epoch if self.by_epoch else 1
        self.begin = int(round(begin * self.scale))
        self.end = max(total_iters - 1, 1) if end is None else int(round(end * self.scale))
        if self.end <= self.begin:
            raise ValueError(f"{type(self).__name__}: end ({self.end} iterations) must come after begin ({self.begin})")

    def progress(self, it: int) -> float:
        """Fraction of this schedule's span done at iteration ``it``, clipped to [0, 1]."""
        return min(max((it - self.begin) / (self.end - self.begin), 0.0), 1.0)

    def factor(self, it: int) -> float:
        raise NotImplementedError

    def momentum(self, it: int) -> Optional[float]:
        """A momentum (SGD) / beta1 (Adam) value to set, or None to leave it alone."""
        return None


@SCHEDULERS.register()
class LinearWarmup(LRSchedule):
    """Factor rises linearly from ``start_factor`` at ``begin`` to 1 at ``end``, then stays 1."""

    def __init__(self, end: float, start_factor: float = 0.001, **kw):
        super().__init__(end=end, **kw)
        self.start_factor = start_factor

    def factor(self, it: int) -> float:
        return self.start_factor + (1.0 - self.start_factor) * self.progress(it)


@SCHEDULERS.register()
class ConstantLR(LRSchedule):
    """Factor ``factor`` inside ``[begin, end)``, 1 elsewhere."""

    def __init__(self, factor: float = 1.0, **kw):
        super().__init__(**kw)
        self.value = factor

    def factor(self, it: int) -> float:
        return self.value if self.begin <= it < self.end else 1.0


@SCHEDULERS.register()
class CosineAnnealing(LRSchedule):
    """Half-cosine from 1 to ``eta_min_ratio`` over ``[begin, end]``."""

    def __init__(self, eta_min_ratio: float = 0.0, **kw):
        super().__init__(**kw)
        self.eta_min_ratio = eta_min_ratio

    def factor(self, it: int) -> float:
        return self.eta_min_ratio + (1 - self.eta_min_ratio) * 0.5 * (1 + math.cos(math.pi * self.progress(it)))


@SCHEDULERS.register()
class ExponentialDecay(LRSchedule):
    """Exponential decay from the base LR to ``final_lr`` (or ``final_factor`` x base) over ``[begin, end]``.

    The DROW / DR-SPAAM schedule: Adam at 1e-3 decaying to 1e-6.
    """

    def __init__(self, final_lr: Optional[float] = None, final_factor: Optional[float] = None, **kw):
        super().__init__(**kw)
        if (final_lr is None) == (final_factor is None):
            raise ValueError("ExponentialDecay needs exactly one of final_lr, final_factor")
        self.final_lr, self.final_factor = final_lr, final_factor
        self.base_lr: Optional[float] = None  # set by ParamScheduler when final_lr is given

    def factor(self, it: int) -> float:
        final = self.final_factor if self.final_factor is not None else self.final_lr / self.base_lr
        return final ** self.progress(it)


@SCHEDULERS.register()
class StepLR(LRSchedule):
    """Factor ``gamma ** k`` after the k-th milestone (``milestones`` list) or every ``step_size``."""

    def __init__(self, milestones: Optional[Sequence[float]] = None, step_size: Optional[float] = None,
                 gamma: float = 0.1, **kw):
        super().__init__(**kw)
        if (milestones is None) == (step_size is None):
            raise ValueError("StepLR needs exactly one of milestones, step_size")
        self.milestones = None if milestones is None else sorted(int(round(m * self.scale)) for m in milestones)
        self.step = None if step_size is None else max(1, int(round(step_size * self.scale)))
        self.gamma = gamma

    def factor(self, it: int) -> float:
        if self.milestones is not None:
            k = sum(1 for m in self.milestones if it >= m)
        else:
            k = max(0, it - self.begin) // self.step
        return self.gamma ** k


@SCHEDULERS.register()
class OneCycleLR(LRSchedule):
    """One cycle (Smith): LR from ``max_lr/div_factor`` up to ``max_lr`` over ``pct_start`` of the span,
    then cosine down to ``max_lr/(div_factor*final_div_factor)``. The optimizer's ``lr`` is ``max_lr``.

    With ``cycle_momentum`` the momentum (SGD) or beta1 (Adam/AdamW) moves inversely, between
    ``base_momentum`` and ``max_momentum``, as in the CenterPoint / SECOND recipes.
    """

    def __init__(self, pct_start: float = 0.4, div_factor: float = 10.0, final_div_factor: float = 1e4,
                 cycle_momentum: bool = True, base_momentum: float = 0.85, max_momentum: float = 0.95, **kw):
        super().__init__(**kw)
        self.pct_start, self.div, self.final_div = pct_start, div_factor, final_div_factor
        self.cycle_momentum, self.base_m, self.max_m = cycle_momentum, base_momentum, max_momentum

    @staticmethod
    def _cos(a: float, b: float, t: float) -> float:
        return b + (a - b) * 0.5 * (1 + math.cos(math.pi * t))

    def _phase(self, it: int):
        p = self.progress(it)
        if p < self.pct_start:
            return 0, p / self.pct_start
        return 1, (p - self.pct_start) / max(1e-12, 1 - self.pct_start)

    def factor(self, it: int) -> float:
        phase, t = self._phase(it)
        if phase == 0:
            return self._cos(1.0 / self.div, 1.0, t)
        return self._cos(1.0, 1.0 / (self.div * self.final_div), t)

    def momentum(self, it: int) -> Optional[float]:
        if not self.cycle_momentum:
            return None
        phase, t = self._phase(it)
        return self._cos(self.max_m, self.base_m, t) if phase == 0 else self._cos(self.base_m, self.max_m, t)


class ParamScheduler:
    """Applies the product of its schedules' factors to every parameter group's ``initial_lr``."""

    def __init__(self, optimizer: torch.optim.Optimizer, cfgs, total_iters: int, iters_per_epoch: int,
                 by_epoch: bool):
        self.optimizer = optimizer
        for g in optimizer.param_groups:
            g.setdefault("initial_lr", g["lr"])
        if cfgs is None:
            cfgs = []
        elif isinstance(cfgs, dict):
            cfgs = [cfgs]
        self.schedules: List[LRSchedule] = [
            build(c, SCHEDULERS, total_iters=total_iters, iters_per_epoch=iters_per_epoch, loop_by_epoch=by_epoch)
            for c in cfgs]

    def step(self, it: int) -> None:
        """Set LR (and momentum where a schedule drives it) for iteration ``it`` (0-based)."""
        for g in self.optimizer.param_groups:
            f = 1.0
            for s in self.schedules:
                if isinstance(s, ExponentialDecay):
                    s.base_lr = g["initial_lr"]
                f *= s.factor(it)
            g["lr"] = g["initial_lr"] * f
            for s in self.schedules:
                m = s.momentum(it)
                if m is not None:
                    if "betas" in g:
                        g["betas"] = (m, g["betas"][1])
                    elif "momentum" in g:
                        g["momentum"] = m

    def state_dict(self) -> dict:
        return dict(initial_lr=[g["initial_lr"] for g in self.optimizer.param_groups])

    def load_state_dict(self, state: dict) -> None:
        for g, lr in zip(self.optimizer.param_groups, state.get("initial_lr", [])):
            g["initial_lr"] = lr
