"""Engine: the Runner (train / val / test loops), hooks, optimizers, LR schedules, checkpoints, dist.

Importing this package registers the optimizers (OPTIMIZERS), schedules (SCHEDULERS) and hooks (HOOKS).
"""
from . import optimizers, schedulers  # noqa: F401
from .hooks import CheckpointHook, EvalHook, Hook, LoggerHook, LRSchedulerHook  # noqa: F401
from .runner import Runner  # noqa: F401
from .stop_request import StopRequest, TrainingInterrupted  # noqa: F401
