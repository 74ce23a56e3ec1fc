"""A wall-time limit on one run, so that a run whose solver crawls cannot stall a sweep.

A continuous-time run can crawl: LSODA at tight tolerances may take steps of nanoseconds for
minutes where the projection (14) switches the adaptation on and off (seen on
``configs/paper_case1.yaml`` with redrawn estimates). A sweep of a thousand runs must not wait
for it. :func:`time_limit` raises :class:`RunTimeLimitExceeded` in the thread running the block
once ``seconds`` have passed: a timer thread sets the exception asynchronously
(``PyThreadState_SetAsyncExc``), and Python raises it at the run's next bytecode; the
simulation calls Python at every right-hand-side evaluation, so that is within milliseconds.
It works in any thread (a Dask worker runs tasks outside the main thread, where signals
cannot be used) and costs nothing while the run is within its limit.

The limit of a run (:func:`run_time_limit`) is the spec's ``time_limit``, or by default
:data:`SECONDS_PER_SIMULATED_SECOND` per simulated second and at least
:data:`MINIMUM_SECONDS`: runs of the toolkit take 0.04-0.09 s per simulated second on this
project's machine (``benchmarks/README.md``), so the default is about 50-130 times a normal run.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from rled_control.errors import RLEDControlError

#: Default wall-time limit per simulated second [s/s].
SECONDS_PER_SIMULATED_SECOND = 5.0
#: Smallest default wall-time limit [s].
MINIMUM_SECONDS = 30.0


class RunTimeLimitExceeded(RLEDControlError, TimeoutError):  # noqa: N818 (a limit, not a bug)
    """A run took longer than its wall-time limit (raised inside the run, without arguments)."""


def run_time_limit(horizon: float, limit: float | None = None) -> float:
    """The wall-time limit of a run of ``horizon`` simulated seconds [s].

    Args:
        horizon: the run's horizon.  # [s]
        limit: the spec's ``time_limit``, or ``None`` for the default rule.
    """
    if limit is not None:
        return float(limit)
    return max(MINIMUM_SECONDS, SECONDS_PER_SIMULATED_SECOND * float(horizon))


def _raise_in(thread_id: int, exception: type[BaseException] | None) -> None:
    # None clears a pending exception (ctypes passes it as NULL).
    ctypes.pythonapi.PyThreadState_SetAsyncExc(
        ctypes.c_ulong(thread_id), None if exception is None else ctypes.py_object(exception)
    )


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`RunTimeLimitExceeded` in this thread if the block lasts ``seconds``.

    The exception can only be set while the block runs: leaving the block (normally or by an
    exception) disarms the timer under a lock and clears an exception set but not yet raised.
    """
    thread_id = threading.get_ident()
    guard = threading.Lock()
    armed = [True]

    def expire() -> None:
        with guard:
            if armed[0]:
                _raise_in(thread_id, RunTimeLimitExceeded)

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with guard:
            armed[0] = False
        timer.cancel()
        _raise_in(thread_id, None)
