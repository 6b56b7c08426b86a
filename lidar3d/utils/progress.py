"""Progress of a long loop: a tqdm bar on a terminal, plain periodic lines when the output is a file.

A bar redraws itself with carriage returns, which a redirected log turns into one unreadable line; so
when stderr is not a terminal, :class:`Progress` writes one line every ``every_s`` seconds (and at the
end) instead: ``val: 120/500 (24%), 3.1 it/s, 2 min left``. Both go to stderr, so a tool's JSON on
stdout stays clean.
"""
from __future__ import annotations

import sys
import time
from typing import Dict, Iterable, Iterator, Optional
from tqdm import tqdm


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class Progress:
    """``update(n, postfix)`` as work is done, ``close()`` at the end (see module docstring)."""

    def __init__(self, total: Optional[int], desc: str, initial: int = 0, every_s: float = 30.0,
                 enabled: bool = True, stream=None):
        self.total, self.desc, self.n, self.every_s = total, desc, initial, every_s
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.bar = None
        self.postfix: Dict[str, str] = {}
        self._t0 = self._last = time.perf_counter()
        self._start = initial
        if enabled and getattr(self.stream, "isatty", lambda: False)():
            self.bar = tqdm(total=total, initial=initial, desc=desc, dynamic_ncols=True, file=self.stream)

    def update(self, n: int = 1, postfix: Optional[Dict[str, str]] = None) -> None:
        self.n += n
        if postfix is not None:
            self.postfix = postfix
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
            if postfix is not None:
                self.bar.set_postfix(postfix, refresh=False)
            return
        now = time.perf_counter()
        if now - self._last >= self.every_s or (self.total is not None and self.n >= self.total):
            self._last = now
            self.stream.write(self.line(now) + "\n")
            self.stream.flush()

    def line(self, now: Optional[float] = None) -> str:
        now = time.perf_counter() if now is None else now
        rate = (self.n - self._start) / max(now - self._t0, 1e-9)
        text = f"{self.desc}: {self.n}" + (f"/{self.total} ({100 * self.n / max(self.total, 1):.0f}%)"
                                            if self.total else "")
        text += f", {rate:.3g} it/s"
        if self.total and rate > 0 and self.n < self.total:
            text += f", {_duration((self.total - self.n) / rate)} left"
        if self.postfix:
            text += ", " + " ".join(f"{k}={v}" for k, v in self.postfix.items())
        return text

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def track(iterable: Iterable, desc: str, total: Optional[int] = None, enabled: bool = True,
          every_s: float = 30.0) -> Iterator:
    """Iterate ``iterable`` showing its progress (``total`` defaults to ``len(iterable)``)."""
    if total is None:
        try:
            total = len(iterable)  # type: ignore[arg-type]
        except TypeError:
            total = None
    progress = Progress(total, desc, enabled=enabled, every_s=every_s)
    try:
        for item in iterable:
            yield item
            progress.update(1)
    finally:
        progress.close()
