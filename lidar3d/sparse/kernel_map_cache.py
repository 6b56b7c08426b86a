"""Cache of kernel maps shared by every SparseTensor with the same coordinates.

One :class:`KernelMapCache` belongs to one coordinate set. Tensors made with ``replace_feature``
share it, so every layer at one resolution reuses one neighbour search. Downsampling records the
coarse coordinate set as a child cache, so two branches that downsample alike also share maps.
All caches descending from one input share a :class:`SharedMapState`: the ``indice_key`` table
through which ``SparseInverseConv3d`` finds the strided conv it inverts, and a build counter.
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Callable, Hashable, Optional


class SharedMapState:
    """State shared by all coordinate sets of one network forward."""

    def __init__(self):
        self.indice_keys = {}
        self.builds: Counter = Counter()

    def total_builds(self) -> int:
        return sum(self.builds.values())


class KernelMapCache:
    """Kernel maps (and coarse child coordinate sets) of one coordinate set."""

    def __init__(self, shared: Optional[SharedMapState] = None):
        self.entries = {}
        self.shared = shared if shared is not None else SharedMapState()

    def get(self, key: Hashable, builder: Callable[[], Any]) -> Any:
        """The cached value for ``key``, calling ``builder()`` (and counting it) the first time."""
        if key not in self.entries:
            self.entries[key] = builder()
            self.shared.builds[key[0] if isinstance(key, tuple) else key] += 1
        return self.entries[key]

    def child(self) -> "KernelMapCache":
        """A fresh cache for a derived coordinate set, sharing this one's state."""
        return KernelMapCache(self.shared)
