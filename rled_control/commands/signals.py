"""Stop signals of the command line: SIGTERM stops a command the way Ctrl-C (SIGINT) does.

Ctrl-C sends SIGINT, which Python raises as ``KeyboardInterrupt``; a batch scheduler stops a
job with SIGTERM (then SIGKILL after a grace period). :func:`stop_on_sigterm` makes SIGTERM
raise :class:`SignalInterrupt`, itself a ``KeyboardInterrupt``, so that both reach the same
code: the simulation keeps its partial record
(:class:`~rled_control.errors.SimulationInterruptedError`) and ``rled-control run`` writes
it. The first SIGTERM restores the default action, so a second one ends the process at once.

An interrupted command exits with status 128 + the signal number, as a shell reports a
process ended by that signal: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from types import FrameType

from rled_control.errors import RLEDControlError


class SignalInterrupt(RLEDControlError, KeyboardInterrupt):
    """A stop signal (SIGTERM) turned into an interrupt.

    Attributes:
        signum: the signal's number.
        name: its name, e.g. ``"SIGTERM"``.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        self.name = signal.Signals(signum).name
        super().__init__(f"interrupted by {self.name}")


def stop_on_sigterm() -> Callable[[], None]:
    """Make SIGTERM raise :class:`SignalInterrupt`; return the function that undoes it.

    Outside the main thread (where Python cannot set handlers) nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.getsignal(signal.SIGTERM)

    def handler(signum: int, frame: FrameType | None) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process
        raise SignalInterrupt(signum)

    signal.signal(signal.SIGTERM, handler)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)

    return restore


def interrupting_signal(interrupt: BaseException) -> signal.Signals:
    """The signal behind an interrupt: that of a :class:`SignalInterrupt` in its chain.

    The chain is the exception and its ``__cause__`` / ``__context__``; an interrupt
    without a :class:`SignalInterrupt` in it is Ctrl-C, SIGINT.
    """
    seen: set[int] = set()
    current: BaseException | None = interrupt
    while current is not None and id(current) not in seen:
        if isinstance(current, SignalInterrupt):
            return signal.Signals(current.signum)
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return signal.SIGINT


def exit_status(stop: signal.Signals) -> int:
    """The exit status of a command stopped by ``stop``: 128 + its number (130, 143)."""
    return 128 + int(stop)
