"""Checkpoints: atomic writes and safe loads.

A checkpoint is a dict of tensors, numbers, strings, lists and dicts only (model, optimizer,
scheduler and AMP-scaler state, epoch, iteration, position inside the epoch, RNG states, and the
config as a plain dict), so :func:`load_checkpoint` reads it with ``torch.load(weights_only=True)``,
which never unpickles arbitrary objects.

:func:`save_checkpoint` writes to a temporary file in the target folder, fsyncs it and renames it
over the target (``os.replace`` is atomic on POSIX): a crash or error while saving leaves the
previous file intact. Temporary files that a killed save left behind (``.<name>.*.tmp``) are removed
by the next save into that folder; a full disk is reported with the path and the fact that the
previous checkpoint is untouched; the file gets the permissions of any new file under the current
umask (not mkstemp's private 0600), so a team sharing a machine can read it.
"""
from __future__ import annotations

import errno
import glob
import os
import tempfile
from typing import Any, Dict, Optional

import torch
from torch import nn
import warnings


def plain(obj: Any) -> Any:
    """``obj`` with every value turned into something ``weights_only`` loading accepts (others → repr)."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if obj is None or isinstance(obj, (bool, int, float, str, torch.Tensor)):
        return obj
    return repr(obj)


def remove_stale_temporaries(folder: str) -> int:
    """Delete the ``.<name>.*.tmp`` files that killed saves left in ``folder``; returns how many."""
    n = 0
    for tmp in glob.glob(os.path.join(glob.escape(folder), ".*.pth.*.tmp")):
        try:
            os.remove(tmp)
            n += 1
        except OSError:
            pass
    return n


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def save_checkpoint(state: Dict[str, Any], path: str) -> None:
    """Write ``state`` to ``path`` atomically (temporary file + fsync + rename)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    remove_stale_temporaries(folder)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        if os.path.exists(tmp):
            os.remove(tmp)
        if _disk_full(err):
            previous = "the previous checkpoint there is intact" if os.path.exists(path) else "no file was written"
            raise OSError(errno.ENOSPC, f"no space left on device while saving checkpoint {path}; {previous}") from err
        raise
    try:  # make the rename itself durable
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def _disk_full(err: BaseException) -> bool:
    """ENOSPC, also when torch's zip writer wraps it in a RuntimeError ("enforce fail ...")."""
    while err is not None:
        if isinstance(err, OSError) and err.errno in (errno.ENOSPC, errno.EDQUOT):
            return True
        if "No space left on device" in str(err) or "file write failed" in str(err):
            return True
        err = err.__cause__ or err.__context__
    return False


def load_checkpoint(path: str, map_location: Any = "cpu") -> Dict[str, Any]:
    """Load a checkpoint safely (``weights_only=True``); a clear error when the file is missing or broken."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"checkpoint not found: {path}")
    if os.path.getsize(path) == 0:
        raise RuntimeError(f"cannot load checkpoint {path}: the file is empty (0 bytes)")
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # truncated file, foreign pickle, ...
        reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise RuntimeError(f"cannot load checkpoint {path}: {reason}") from err


def load_model_weights(model: nn.Module, path_or_state: Any, strict: bool = True) -> Dict[str, Any]:
    """Load a checkpoint's ``state_dict`` (or a bare state dict) into ``model``; returns the checkpoint."""
    ckpt = load_checkpoint(path_or_state) if isinstance(path_or_state, str) else path_or_state
    state = ckpt.get("state_dict", ckpt) if isinstance(ckpt, dict) else ckpt
    state = {k[len("module."):] if k.startswith("module.") else k: v for k, v in state.items()}
    if strict:
        _check_same_model(model, state, ckpt, path_or_state)
    result = model.load_state_dict(state, strict=strict)
    if not strict and (result.missing_keys or result.unexpected_keys):
        warnings.warn(f"load_from: missing keys {result.missing_keys}, unexpected keys {result.unexpected_keys}")
    return ckpt


def _check_same_model(model: nn.Module, state: Dict[str, Any], ckpt: Any, source: Any) -> None:
    """A checkpoint of another model: one short error naming the file and both models (not torch's
    list of every key)."""
    own = model.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    shapes = [k for k in own if k in state and hasattr(state[k], "shape") and tuple(state[k].shape) != tuple(own[k].shape)]
    if not (missing or unexpected or shapes):
        return
    where = source if isinstance(source, str) else "the given state dict"
    held = ""
    if isinstance(ckpt, dict) and isinstance(ckpt.get("config"), dict) and isinstance(ckpt["config"].get("model"), dict):
        m = ckpt["config"]["model"]
        held = f" holds a {m.get('type', '?')}" + (f" ({m['backbone'].get('type')})" if isinstance(m.get("backbone"), dict) else "")
    detail = []
    if missing:
        detail.append(f"{len(missing)} of this model's {len(own)} tensors missing (e.g. {missing[0]})")
    if unexpected:
        detail.append(f"{len(unexpected)} unknown tensors (e.g. {unexpected[0]})")
    if shapes:
        k = shapes[0]
        detail.append(f"{len(shapes)} of other shape (e.g. {k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)})")
    raise RuntimeError(f"checkpoint {where}{held} does not fit {type(model).__name__}: {'; '.join(detail)}")


def find_latest(work_dir: str) -> Optional[str]:
    path = os.path.join(work_dir, "latest.pth")
    return path if os.path.isfile(path) else None
