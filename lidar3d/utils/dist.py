"""Distributed helpers: process-group setup from torchrun's environment, rank queries, gathering.

``torchrun --nproc_per_node=N tools/train.py CFG`` sets ``RANK``, ``WORLD_SIZE`` and ``LOCAL_RANK``;
:func:`init_dist_from_env` starts the process group (gloo on CPU, nccl on CUDA). Every helper here
works unchanged in a single process, where it is a no-op.
"""
from __future__ import annotations

import os
from typing import Any, List

import torch
import torch.distributed as dist


def is_dist() -> bool:
    return dist.is_available() and dist.is_initialized()


def get_rank() -> int:
    return dist.get_rank() if is_dist() else 0


def get_world_size() -> int:
    return dist.get_world_size() if is_dist() else 1


def is_main_process() -> bool:
    return get_rank() == 0


def launched_by_torchrun() -> bool:
    return int(os.environ.get("WORLD_SIZE", "1")) > 1


def init_dist_from_env(device: str) -> torch.device:
    """Start the process group when launched by torchrun; return this process's device.

    ``device`` is 'cpu', 'cuda' or 'cuda:K'; under torchrun with CUDA each process takes the GPU
    ``LOCAL_RANK``.
    """
    dev = torch.device(device)
    if not launched_by_torchrun():
        return dev
    if dev.type == "cuda":
        dev = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
        torch.cuda.set_device(dev)
    if not is_dist():
        dist.init_process_group(backend="nccl" if dev.type == "cuda" else "gloo")
    return dev


def barrier() -> None:
    if is_dist():
        dist.barrier()


def all_gather_object(obj: Any) -> List[Any]:
    """``[obj from rank 0, obj from rank 1, ...]`` (a one-element list in a single process)."""
    if not is_dist():
        return [obj]
    out: List[Any] = [None] * get_world_size()
    dist.all_gather_object(out, obj)
    return out


def broadcast_object(obj: Any, src: int = 0) -> Any:
    """``obj`` as held by rank ``src``, on every rank."""
    if not is_dist():
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=src)
    return box[0]


def any_across_ranks(flag: bool, device: torch.device) -> bool:
    """True when ``flag`` is true on at least one rank (so all ranks take the same branch)."""
    if not is_dist():
        return bool(flag)
    t = torch.tensor([1.0 if flag else 0.0], device=device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return bool(t.item() > 0)
