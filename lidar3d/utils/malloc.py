"""Keep freed memory in the process: glibc malloc settings for CPU training.

glibc serves every block above its mmap threshold (128 KiB at start, raised up to 32 MiB as such
blocks are freed) with a fresh ``mmap`` and gives it back with ``munmap`` when it is freed, and it
trims the heap's free top above 128 KiB. A training step allocates and frees the same large
activations and gradients every iteration, so each step page-faults all of them in again, and the
kernel zeroes every page first. On a CPU that system time is a large share of a step
(``python tools/benchmark.py malloc``). ``keep_freed_memory`` fixes the threshold at its largest
value and raises the trim threshold, so the blocks are reused from the heap instead; the process then
keeps up to about ``trim_mib`` of freed memory. The arithmetic, and so every result, is unchanged.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys

# mallopt(3) parameter numbers (glibc's malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_MAX = 32 << 20      # glibc refuses a larger mmap threshold on 64-bit systems


def keep_freed_memory(trim_mib: int = 1024) -> bool:
    """Set glibc's mmap threshold to 32 MiB and its trim threshold to ``trim_mib`` MiB for this
    process. Returns False, changing nothing, where the C library is not glibc (macOS, Windows, musl)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
        libc.gnu_get_libc_version       # only glibc has it: musl's mallopt does nothing
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    trim = min(int(trim_mib) << 20, 2 ** 31 - 1)
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX)) and bool(mallopt(M_TRIM_THRESHOLD, trim))
