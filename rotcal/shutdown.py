"""One way for a run to end when the process is told to stop: SIGINT, SIGTERM or SIGHUP.

While the handlers are installed (by the command line), the first of these signals during
a run (`start_raising()`) raises `Interrupted` in the main thread, wherever the run is: the
interpreter then stops the machine and writes its record as aborted, naming the signal. From
that moment, and once a run writes its record and commits its calibration
(`stop_raising()`), a signal is caught and passed over: a second Ctrl-C cannot cut the
shutdown short and leave a half-written record or a calibration without its run.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, ClassVar

SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                if hasattr(signal, name))


class Interrupted(BaseException):
    """The process was signalled to stop. A BaseException, like KeyboardInterrupt, so that
    no `except Exception` on the way swallows it."""

    def __init__(self, signal_name: str) -> None:
        self.signal_name = signal_name
        super().__init__(f"interrupted by {signal_name}")


class _State:
    installed: ClassVar[bool] = False
    raising: ClassVar[bool] = True


def _handler(signum: int, frame: FrameType | None) -> None:
    name = signal.Signals(signum).name
    if _State.raising:
        _State.raising = False  # the shutdown that follows runs to its end
        raise Interrupted(name)


def install_signal_handlers() -> dict[int, Any]:
    """Install the handlers; returns the ones they replace. A signal the process was started
    with ignored (`nohup`, a background job's SIGINT) stays ignored."""
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _State.installed, _State.raising = True, True
    for s, handler in previous.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, _handler)
    return previous


@contextmanager
def handling_signals() -> Iterator[None]:
    """The handlers for the duration; the previous ones are restored after."""
    previous = install_signal_handlers()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _State.installed = False


def start_raising() -> None:
    """A run begins: while the handlers are installed, the next signal interrupts it (a
    process, or a test, may run several)."""
    if _State.installed:
        _State.raising = True


def stop_raising() -> None:
    """The run is ending (aborting, or writing its record and committing its calibration):
    from now on a signal is passed over, never raised, so nothing can cut that short."""
    _State.raising = False


def ignore_signals() -> None:
    """The command is done: a signal from now until the process exits is ignored, so the
    exit status is its own. (Python restores the default handlers as it shuts down, and
    library threads would take a signal merely blocked in the main thread.)"""
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
