"""Keep a dataset's samples in memory: small 2D-laser runs on the synthetic paired world re-read the same
few frames every epoch, and generating one frame (3D ray casting) costs more than a training step."""
from __future__ import annotations

from typing import Any, Dict, Sequence

from ..datasets.base import BaseDataset
from ..registry import DATASETS, build


@DATASETS.register()
class CachedDataset(BaseDataset):
    """``dataset`` (config or instance), each sample computed once; ``drop_keys`` are removed first
    (by default the 3D cloud and its masks, which 2D-laser detectors never read)."""

    def __init__(self, dataset, drop_keys: Sequence[str] = ("points", "pts_semantic_mask", "pts_instance_mask"),
                 pipeline=None, test_mode: bool = False):
        super().__init__(pipeline=pipeline, test_mode=test_mode)
        self.dataset = build(dataset, DATASETS) if isinstance(dataset, dict) else dataset
        self.CLASSES = getattr(self.dataset, "CLASSES", ())
        self.drop_keys = tuple(drop_keys)
        self._cache: Dict[int, Dict[str, Any]] = {}

    def __len__(self) -> int:
        return len(self.dataset)

    def get_sample(self, index: int) -> Dict[str, Any]:
        if index not in self._cache:
            sample = {k: v for k, v in self.dataset[index].items() if k not in self.drop_keys}
            self._cache[index] = sample
        return dict(self._cache[index])
