"""Caches for generated worlds: an LRU for scenes and scans, and an optional whole-sample cache.

Both live in the dataset instance, so every DataLoader worker has its own."""
from __future__ import annotations

import copy
from collections import OrderedDict
from typing import Any, Callable, Hashable


class LRUCache:
    """Keep the ``capacity`` most recently used values; ``capacity=0`` disables caching."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self._data: "OrderedDict[Hashable, Any]" = OrderedDict()

    def get(self, key: Hashable, make: Callable[[], Any]) -> Any:
        if key in self._data:
            self._data.move_to_end(key)
            return self._data[key]
        value = make()
        if self.capacity > 0:
            self._data[key] = value
            if len(self._data) > self.capacity:
                self._data.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._data)


class SampleCache:
    """Optional memory cache of whole generated samples (before the pipeline), for multi-epoch runs.

    Returns a deep copy every time, so transforms that edit arrays in place never change the cache.
    ``enabled=False`` makes it a pass-through.
    """

    def __init__(self, enabled: bool):
        self.enabled = bool(enabled)
        self._data = {}

    def get(self, index: int, make: Callable[[], Any]) -> Any:
        if not self.enabled:
            return make()
        if index not in self._data:
            self._data[index] = make()
        return copy.deepcopy(self._data[index])

    def __len__(self) -> int:
        return len(self._data)
