"""StopRequest: turn the first SIGINT / SIGTERM of a training run into a clean stop.

The first signal only records itself; the runner reads it between iterations, writes ``latest.pth``
with a consistent model, optimizer, schedule and RNG state, and exits. A second signal has the
signal's usual effect at once (KeyboardInterrupt for SIGINT, termination for SIGTERM), for a run
that must not wait for a long validation to finish. Outside the main thread, where Python cannot
install signal handlers, the request is inert and signals keep their usual effect.
"""
from __future__ import annotations

import signal
import threading
from typing import Dict, Optional

STOP_SIGNALS = ("SIGINT", "SIGTERM")


class StopRequest:
    """Context manager: while active, ``signum`` is the first stop signal received (None before)."""

    def __init__(self) -> None:
        self.signum: Optional[int] = None
        self._previous: Dict[int, object] = {}

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is not threading.main_thread():
            return self
        for name in STOP_SIGNALS:
            sig = getattr(signal, name, None)
            previous = signal.getsignal(sig) if sig is not None else None
            # No such signal here, a handler installed outside Python, or a signal the process was
            # started to ignore (SIGINT of a background job `cmd &`): leave it as it is.
            if previous is None or previous is signal.SIG_IGN:
                continue
            signal.signal(sig, self._handle)
            self._previous[sig] = previous
        return self

    def __exit__(self, *exc) -> None:
        self._restore()

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else ""

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
            return
        self._restore()
        signal.raise_signal(signum)

    def _restore(self) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()


class TrainingInterrupted(RuntimeError):
    """Raised by ``Runner.train`` after a stop signal, once the hooks have saved the state."""

    def __init__(self, signum: int, iteration: int):
        self.signum, self.iteration = int(signum), int(iteration)
        super().__init__(f"training stopped by {signal.Signals(self.signum).name} after iteration {iteration}")
