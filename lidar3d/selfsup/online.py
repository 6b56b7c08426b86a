"""Online fine-tuning on pseudo-labels (thesis 5.5.4): a robot streams scans, labels them from its camera
as they come, and makes small updates from a pretrained detector.

The thesis found that batches drawn from one short stretch of a sequence overfit, while batches mixing
scenes improve AP after few updates. :class:`ReplayBuffer` keeps a reservoir sample of everything
labelled so far (uniform over the stream), so each batch mixes old and new scenes;
``replay=False`` uses the last ``batch_size`` frames instead (the in-sequence baseline).
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional

import numpy as np
import torch

from ..datasets.collate import collate, move_to
from .frame_labels import TargetConfig, label_sample
from .pseudo_labels import PseudoLabelConfig
from .split_update import split_update_step

DROP_KEYS = ("points", "pts_semantic_mask", "pts_instance_mask")


class ReplayBuffer:
    """Reservoir sample of at most ``capacity`` items (seeded); ``sample(k)`` draws k distinct items."""

    def __init__(self, capacity: int = 256, seed: int = 0):
        if capacity < 1:
            raise ValueError(f"ReplayBuffer capacity must be >= 1, got {capacity}")
        self.capacity, self.items, self.seen = int(capacity), [], 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.items)

    def add(self, item: Any) -> None:
        self.seen += 1
        if len(self.items) < self.capacity:
            self.items.append(item)
        else:
            j = int(self.rng.integers(self.seen))
            if j < self.capacity:
                self.items[j] = item

    def sample(self, k: int) -> List[Any]:
        idx = self.rng.choice(len(self.items), size=min(k, len(self.items)), replace=False)
        return [self.items[i] for i in idx]


def pseudo_labelled(sample: Dict[str, Any], source: str, cfg: PseudoLabelConfig, targets: TargetConfig,
                    jrdb_laser_z: float = -0.5) -> Optional[Dict[str, Any]]:
    """The 2D-laser part of ``sample`` with pseudo-label supervision, None when no beam is labelled."""
    fl = label_sample(sample, source, cfg, targets, jrdb_laser_z)
    if not (fl.cls >= 0).any():
        return None
    out = {k: v for k, v in sample.items() if k not in DROP_KEYS}
    out.update(gt_centers=fl.centers, cls_target=fl.cls.astype(np.int64), reg_mask=fl.reg_mask)
    return out


class OnlineFinetuner:
    """Stream -> pseudo-label -> buffer -> an update every ``update_every`` labelled frames.

    ``evaluate(model) -> dict`` runs every ``eval_every`` updates (and before the first); the history
    of (updates, frames seen, metrics) is in ``self.history``.
    """

    def __init__(self, model, optimizer, batch_size: int = 8, buffer_size: int = 256, replay: bool = True,
                 update_every: int = 1, eval_every: int = 10, evaluate: Optional[Callable] = None,
                 source: str = "detections", pseudo_label: Optional[dict] = None, seed: int = 0,
                 grad_clip: Optional[float] = None, device: Optional[str] = None):
        self.model, self.optimizer = model, optimizer
        self.batch_size, self.replay = int(batch_size), bool(replay)
        self.buffer = ReplayBuffer(buffer_size, seed) if replay else None
        self.recent: List[Dict[str, Any]] = []
        self.update_every, self.eval_every, self.evaluate = int(update_every), int(eval_every), evaluate
        self.source, self.cfg, self.targets = source, PseudoLabelConfig(**(pseudo_label or {})), TargetConfig()
        self.grad_clip = grad_clip
        self.device = torch.device(device) if device else next(model.parameters()).device
        self.updates = self.frames = self.labelled = 0
        self.history: List[Dict[str, Any]] = []
        self.losses: List[float] = []

    def _log_eval(self) -> None:
        if self.evaluate is not None:
            self.model.eval()
            metrics = self.evaluate(self.model)
            self.history.append(dict(updates=self.updates, frames=self.frames, **metrics))

    def observe(self, sample: Dict[str, Any]) -> Optional[Dict[str, float]]:
        """Take one streamed sample; returns the update's losses when an update ran."""
        if self.frames == 0 and not self.history:
            self._log_eval()
        self.frames += 1
        item = pseudo_labelled(sample, self.source, self.cfg, self.targets)
        if item is None:
            return None
        self.labelled += 1
        if self.replay:
            self.buffer.add(item)
        self.recent = (self.recent + [item])[-self.batch_size:]
        if self.labelled % self.update_every:
            return None
        batch_items = self.buffer.sample(self.batch_size) if self.replay else self.recent
        self.model.train()
        logs = split_update_step(self.model, move_to(collate(batch_items), self.device), self.optimizer,
                                 self.grad_clip)
        self.updates += 1
        self.losses.append(logs["loss"])
        if self.eval_every and self.updates % self.eval_every == 0:
            self._log_eval()
        return logs
