"""Training memory as autograd sees it: bytes of the tensors saved for backward."""
from __future__ import annotations

import torch


class SavedTensorBytes:
    """Context manager summing the bytes of unique storages that autograd saves for backward.

    Views of one storage count once. Storages are told apart by identity (not by data pointer), so the
    count also works on the shape-only ``meta`` device, where every pointer is 0::

        with SavedTensorBytes() as saved:
            loss = model(x).sum()
        print(saved.bytes)
    """

    def __init__(self):
        self.bytes = 0
        self._seen = set()

    def _pack(self, t: torch.Tensor) -> torch.Tensor:
        storage = t.untyped_storage()
        if storage._cdata not in self._seen:
            self._seen.add(storage._cdata)
            self.bytes += storage.nbytes()
        return t

    def __enter__(self) -> "SavedTensorBytes":
        self._ctx = torch.autograd.graph.saved_tensors_hooks(self._pack, lambda t: t)
        self._ctx.__enter__()
        return self

    def __exit__(self, *exc) -> bool:
        self._ctx.__exit__(*exc)
        return False
