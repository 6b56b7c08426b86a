"""StopRequest: the first SIGINT / SIGTERM is recorded, a second has its usual effect, handlers come back."""
import os
import signal
import threading

import pytest

from lidar3d.engine import StopRequest, TrainingInterrupted


@pytest.fixture(autouse=True)
def python_sigint():
    """SIGINT raising KeyboardInterrupt, as in a terminal, even where the tests run as a background job."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_first_signal_is_recorded_and_the_handlers_are_restored():
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with StopRequest() as stop:
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested and stop.signum == signal.SIGTERM and stop.name == "SIGTERM"
    assert {s: signal.getsignal(s) for s in before} == before


def test_second_sigint_raises_keyboard_interrupt():
    with pytest.raises(KeyboardInterrupt):
        with StopRequest() as stop:
            os.kill(os.getpid(), signal.SIGINT)
            assert stop.signum == signal.SIGINT
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(100):   # the interpreter runs the restored handler at its next check
                pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_outside_the_main_thread_it_installs_nothing():
    seen = []

    def worker():
        with StopRequest() as stop:
            seen.append((stop.requested, signal.getsignal(signal.SIGTERM)))

    before = signal.getsignal(signal.SIGTERM)
    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert seen == [(False, before)]


def test_training_interrupted_names_the_signal_and_iteration():
    e = TrainingInterrupted(signal.SIGINT, 14)
    assert (e.signum, e.iteration) == (2, 14) and "SIGINT after iteration 14" in str(e)


def test_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)   # as in a background job `cmd &`
    try:
        with StopRequest() as stop:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGINT)
            assert not stop.requested
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
