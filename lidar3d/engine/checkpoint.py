"""Checkpoints: atomic writes and safe loads.

A checkpoint is a dict of tensors, numbers, strings, lists and dicts only (model, optimizer,
scheduler and AMP-scaler state, epoch, iteration, position inside the epoch, RNG states, and the
config as a plain dict), so :func:`load_checkpoint` reads it with ``torch.load(weights_only=True)``,
which never unpickles arbitrary objects.

:func:`save_checkpoint` writes to a temporary file in the target folder, fsyncs it and renames it
over the target (``os.replace`` is atomic on POSIX): a crash or error while saving leaves the
previous file intact.
"""
from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, Optional

import torch
from torch import nn


def plain(obj: Any) -> Any:
    """``obj`` with every value turned into something ``weights_only`` loading accepts (others → repr)."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if obj is None or isinstance(obj, (bool, int, float, str, torch.Tensor)):
        return obj
    return repr(obj)


def save_checkpoint(state: Dict[str, Any], path: str) -> None:
    """Write ``state`` to ``path`` atomically (temporary file + fsync + rename)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    try:  # make the rename itself durable
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def load_checkpoint(path: str, map_location: Any = "cpu") -> Dict[str, Any]:
    """Load a checkpoint safely (``weights_only=True``); a clear error when the file is missing or broken."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # truncated file, foreign pickle, ...
        raise RuntimeError(f"cannot load checkpoint {path}: {err}") from err


def load_model_weights(model: nn.Module, path_or_state: Any, strict: bool = True) -> Dict[str, Any]:
    """Load a checkpoint's ``state_dict`` (or a bare state dict) into ``model``; returns the checkpoint."""
    ckpt = load_checkpoint(path_or_state) if isinstance(path_or_state, str) else path_or_state
    state = ckpt.get("state_dict", ckpt) if isinstance(ckpt, dict) else ckpt
    state = {k[len("module."):] if k.startswith("module.") else k: v for k, v in state.items()}
    result = model.load_state_dict(state, strict=strict)
    if not strict and (result.missing_keys or result.unexpected_keys):
        import warnings
        warnings.warn(f"load_from: missing keys {result.missing_keys}, unexpected keys {result.unexpected_keys}")
    return ckpt


def find_latest(work_dir: str) -> Optional[str]:
    path = os.path.join(work_dir, "latest.pth")
    return path if os.path.isfile(path) else None
