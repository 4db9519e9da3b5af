"""The signal handlers: the first signal of a run raises, the shutdown is never cut short."""

from __future__ import annotations

import os
import signal
import time

import pytest

from rotcal import shutdown


def _signal_self(signum: int) -> None:
    os.kill(os.getpid(), signum)
    time.sleep(0.05)  # the handler runs in the main thread, here


@pytest.mark.parametrize("signum", shutdown.SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_the_first_signal_raises_and_later_ones_are_passed_over(signum: int) -> None:
    with shutdown.handling_signals():
        with pytest.raises(shutdown.Interrupted) as raised:
            _signal_self(signum)
        assert raised.value.signal_name == signal.Signals(signum).name
        _signal_self(signum)  # during the shutdown: nothing is raised
        shutdown.start_raising()  # the next run of the same process
        with pytest.raises(shutdown.Interrupted):
            _signal_self(signal.SIGTERM)


def test_once_stopped_a_signal_is_passed_over_and_the_handlers_are_restored() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with shutdown.handling_signals():
        shutdown.stop_raising()
        _signal_self(signal.SIGTERM)
    assert signal.getsignal(signal.SIGTERM) == before


def test_without_handlers_start_raising_arms_nothing() -> None:
    """A library caller that installed no handlers keeps Python's own (KeyboardInterrupt)."""
    shutdown.start_raising()
    assert signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, signal.SIG_IGN)
