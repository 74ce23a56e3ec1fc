"""Stop signals held while a run's record is completed and written, then acted on.

Ctrl-C (SIGINT) and SIGTERM stop ``rled-control run`` where they land
(:mod:`rled_control.commands.signals` turns SIGTERM into the same interrupt as Ctrl-C). While
the run computes, that is what keeps its promise, "Ctrl-C stops and keeps what was computed":
the simulation catches the interrupt and keeps the samples it has
(:class:`~rled_control.errors.SimulationInterruptedError`). Once a record is complete,
stopping at once loses it: an interrupt while the result's arrays are assembled, or while
``result.npz`` and ``summary.json`` are written, leaves no record at all (a file is written
to a temporary name and renamed, so it is whole or absent).

The design, region by region:

* **setup, integration, recording** stop at once: they keep what they computed (the
  recording measures the states and evaluates the controller in batches and keeps the
  batches done). Holding a signal there would leave Ctrl-C unanswered for as long as the
  phase lasts: the Python path records at tens of µs per sample, minutes for 10⁶ samples.
* **completing and writing the record** (the sampled mode's copy of its rows into the
  record, the result's arrays, ``result.npz``, ``summary.json``) holds the signal: there is
  nothing smaller to keep than the whole, and a half-written file is worth nothing, so the
  only way to keep what was computed is to finish. A notice says at once that the signal
  was received; when the region ends, the previous handlers are back and the signal is
  handed to its own handler, which raises there (``KeyboardInterrupt``, or
  :class:`~rled_control.commands.signals.SignalInterrupt` for SIGTERM), so the command
  still exits 130 or 143, with the record complete on disk.
* a **second** signal while one is held is handed on at once: the way to stop a long write
  (a 500 MB ``result.npz`` compresses for a minute), losing what it was writing.

In code: the command wraps the run and the writing in :func:`hold_signals` with
``held=False`` (the signals act at once); the simulation calls :func:`hold_from_here` at
the moment its record is complete, and from there to the end of the hold the signals wait;
:func:`interruptible` opens a region inside that stops at once again (the figures, which
are drawn after the record is written: an interrupt there costs only figures).

The handlers are installed only in the main thread (Python delivers signals there and
refuses handlers elsewhere) and only for a signal whose handler is a Python function (the
default SIGINT handler, the command line's SIGTERM handler): an ignored signal stays
ignored and a signal left to the system's default keeps it. Outside a hold (a library
caller, a worker thread) :func:`hold_from_here` and :func:`interruptible` change nothing,
so library code can mark its regions whether or not a caller holds.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = ["STOP_SIGNALS", "hold_from_here", "hold_signals", "interruptible"]

#: The signals a hold defers: Ctrl-C and a batch scheduler's stop.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_Handler = Callable[[int, FrameType | None], Any]


class _Hold:
    """The handler of a hold: remembers a stop signal, or hands it on at once.

    Attributes:
        previous: the handler each held signal had before (Python functions only).
        pending: the signals received and not yet handed on, in order.
        regions: the nested regions, innermost last: ``True`` for an interruptible one.
        notice: the line written to standard error when a signal is held (``{signal}`` is
            its name), or ``None``.
    """

    def __init__(self, previous: dict[int, _Handler], notice: str | None, held: bool) -> None:
        self.previous = previous
        self.pending: list[int] = []
        self.regions: list[bool] = [not held]
        self.notice = notice

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.regions[-1] or self.pending:  # interruptible, or a second signal: at once
            self.previous[signum](signum, frame)
            return
        self.pending.append(signum)
        if self.notice is not None:
            text = self.notice.format(signal=signal.Signals(signum).name)
            try:  # a raw write: the handler may run inside another write to sys.stderr
                os.write(2, (text + "\n").encode())
            except OSError:
                pass

    def hand_on(self) -> None:
        """Hand the first pending signal to its previous handler (which usually raises)."""
        if self.pending:
            signum = self.pending[0]
            self.pending.clear()
            self.previous[signum](signum, None)


def _active_hold() -> _Hold | None:
    """The hold whose handler is installed, if any (only the main thread sees one)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    for number in STOP_SIGNALS:
        handler = signal.getsignal(number)
        if isinstance(handler, _Hold):
            return handler
    return None


@contextmanager
def hold_signals(notice: str | None = None, *, held: bool = True) -> Iterator[None]:
    """Hold SIGINT and SIGTERM inside; on leaving, hand the first one to its handler.

    With ``held`` false the signals act at once until the code inside calls
    :func:`hold_from_here`. Inside a hold already, a nested hold is a held region of it
    (its signals are handed on when the region around it allows). Leaving the outermost
    hold restores the previous handlers (a handler replaced meanwhile stays replaced), then
    hands the first signal received on to its previous handler, which raises there:
    ``KeyboardInterrupt`` for SIGINT. When the region is left by an exception, that
    exception goes on and a held signal is dropped: the process is stopping anyway, and the
    exception says why. A second signal while one is held is handed on at once. Outside the
    main thread nothing changes.

    Args:
        notice: written to standard error when a signal is held (``{signal}`` is replaced
            by its name, e.g. ``SIGINT``), or ``None`` for no notice.
        held: hold from the start (default), or only from :func:`hold_from_here` on.
    """
    outer = _active_hold()
    if outer is not None:
        outer.regions.append(not held)
        try:
            yield
        finally:
            outer.regions.pop()
        if outer.regions[-1]:  # back in a region that stops at once: act on what was held
            outer.hand_on()
        return
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous: dict[int, _Handler] = {}
    for stop in STOP_SIGNALS:
        handler = signal.getsignal(stop)
        if callable(handler):
            previous[int(stop)] = handler
    hold = _Hold(previous, notice, held)
    for signum in previous:
        signal.signal(signum, hold)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            if signal.getsignal(signum) is hold:
                signal.signal(signum, handler)
    hold.hand_on()


def hold_from_here() -> None:
    """From here to the end of the current region of the active hold, hold the signals.

    What a computation calls once it holds a complete record that only needs assembling and
    writing. Without an active hold (or outside the main thread), nothing happens.
    """
    hold = _active_hold()
    if hold is not None:
        hold.regions[-1] = False


@contextmanager
def interruptible() -> Iterator[None]:
    """Inside a hold, a region where stop signals act at once (it keeps what it computed).

    A signal already held is handed on when the region starts. Outside a hold (or outside
    the main thread) nothing changes: the signals act at once anyway.
    """
    hold = _active_hold()
    if hold is None:
        yield
        return
    hold.regions.append(True)
    try:
        hold.hand_on()
        yield
    finally:
        hold.regions.pop()
