"""BaseDataset: a map-style dataset of sample dicts (the sample contract of docs/architecture.md) with a transform pipeline."""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

from torch.utils.data import Dataset

from ..registry import TRANSFORMS, build


class Compose:
    """Apply transforms in order; each takes and returns a sample dict (``None`` drops the sample)."""

    def __init__(self, transforms: Optional[Sequence[Any]] = None):
        self.transforms = [build(t, TRANSFORMS) if isinstance(t, dict) else t for t in (transforms or [])]

    def __call__(self, sample: Dict[str, Any]) -> Optional[Dict[str, Any]]:
        for t in self.transforms:
            sample = t(sample)
            if sample is None:
                return None
        return sample

    def __repr__(self) -> str:
        return f"Compose({self.transforms})"


class BaseDataset(Dataset):
    """Subclasses implement ``__len__`` and ``get_sample(index) -> dict``; the pipeline runs after.

    ``CLASSES`` (a tuple of class names) is the label space; ``metainfo`` tells models and metrics
    about it so configs need not repeat the number of classes.
    """

    CLASSES: tuple = ()

    def __init__(self, pipeline: Optional[List[dict]] = None, test_mode: bool = False):
        self.pipeline = Compose(pipeline)
        self.test_mode = test_mode
        #: the training epoch of the next ``__getitem__`` (set by the runner's ``SeededDataset``);
        #: stamped into ``meta['epoch']`` so that seeded transforms draw per (seed, index, epoch)
        self.epoch: Optional[int] = None

    @property
    def metainfo(self) -> Dict[str, Any]:
        return dict(classes=tuple(self.CLASSES), dataset=type(self).__name__)

    def get_sample(self, index: int) -> Dict[str, Any]:
        raise NotImplementedError(f"{type(self).__name__} must implement get_sample(index)")

    def __getitem__(self, index: int) -> Dict[str, Any]:
        sample = self.get_sample(index)
        meta = sample.setdefault("meta", {})
        meta.setdefault("index", int(index))
        if self.epoch is not None:
            meta["epoch"] = int(self.epoch)
        out = self.pipeline(sample)
        if out is None:
            raise RuntimeError(f"{type(self).__name__}[{index}]: the pipeline dropped the sample "
                               f"(frame {sample.get('meta', {}).get('frame_id', index)})")
        return out
