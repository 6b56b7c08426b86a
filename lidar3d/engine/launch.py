"""Command-line conventions shared by ``tools/train.py`` and ``tools/test.py``: ``--launcher``,
``--threads`` and ``--amp``, and a note when the thread count would oversubscribe the machine.

``--launcher pytorch`` (MMDetection3D's spelling) requires the environment that ``torchrun`` sets;
``none`` (the default) still detects torchrun by itself. On a machine that already runs other jobs,
torch's default of one thread per core makes every job slower than one thread each would: the tools
say so at start-up and name ``--threads`` / ``OMP_NUM_THREADS=1``.
"""
from __future__ import annotations

import os
import sys
from typing import Callable, Optional

import torch

from ..utils.dist import launched_by_torchrun


def add_launch_arguments(parser) -> None:
    parser.add_argument("--launcher", choices=["none", "pytorch"], default="none",
                        help="'pytorch': launched by torchrun (checked); 'none': torchrun is still detected")
    parser.add_argument("--threads", type=int, help="torch CPU threads (default: torch's, one per core)")
    parser.add_argument("--amp", action="store_true",
                        help="mixed precision: float16 on CUDA; bfloat16 on a CPU where it is faster")


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr)


def apply_launch_arguments(args, cfg, log: Callable[[str], None] = _stderr) -> None:
    """Check ``--launcher``, set ``--threads``, put ``--amp`` into ``cfg`` and note oversubscription."""
    if args.launcher == "pytorch" and not launched_by_torchrun():
        raise SystemExit("--launcher pytorch: start the tool with torchrun, e.g. "
                         "torchrun --nproc_per_node=2 tools/train.py CONFIG --launcher pytorch")
    if args.threads is not None:
        if args.threads < 1:
            raise SystemExit(f"--threads must be at least 1, got {args.threads}")
        torch.set_num_threads(args.threads)
    else:
        note = oversubscription_note()
        if note:
            log(note)
    if args.amp:
        cfg.amp = True


def oversubscription_note(threads: Optional[int] = None, load: Optional[float] = None,
                          cores: Optional[int] = None) -> str:
    """A hint when ``threads`` more busy threads than the free cores would be started ('' otherwise)."""
    threads = torch.get_num_threads() if threads is None else threads
    cores = (os.cpu_count() or 1) if cores is None else cores
    if load is None:
        try:
            load = os.getloadavg()[0]
        except OSError:
            return ""
    if threads <= 1 or threads + load <= cores + 0.5:
        return ""
    return (f"note: torch will use {threads} threads on {cores} cores that already carry a load of {load:.1f}; "
            f"oversubscribed cores slow every job down. Pass --threads N (with several jobs at once, "
            f"OMP_NUM_THREADS=1 for each is usually fastest in total).")
