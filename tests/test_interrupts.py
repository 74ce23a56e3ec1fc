"""Stop signals held while a record is completed (rled_control.support.interrupts), in this process.

Real signals: each test sends SIGINT or SIGTERM to this very process with ``os.kill`` (Python
runs the handler at the next bytecode of the main thread), and checks where the interrupt
comes out. The command line's own processes are ``tests/test_record_signals.py``'s.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from rled_control.commands.signals import SignalInterrupt, stop_on_sigterm
from rled_control.controllers import SPIDController
from rled_control.errors import SimulationInterruptedError
from rled_control.integration.settings import SimulationSettings
from rled_control.simulation import run_closed_loop
from rled_control.support.interrupts import hold_from_here, hold_signals, interruptible
from tests import spid_setup as paper


def _signal_self(signum: int) -> None:
    """Send ``signum`` to this process and give Python the bytecodes to run its handler."""
    os.kill(os.getpid(), signum)
    for _ in range(1000):  # the handler runs between bytecodes of the main thread
        pass


@pytest.fixture
def sigterm_raises() -> Iterator[None]:
    """SIGTERM raises SignalInterrupt for the test, as under the command line."""
    restore = stop_on_sigterm()
    try:
        yield
    finally:
        restore()


def test_a_held_signal_is_raised_when_the_hold_ends() -> None:
    """SIGINT inside a hold runs nothing at once; the code goes on; the exit raises it.

    The previous handler (Python's default one) is back after the hold.
    """
    before = signal.getsignal(signal.SIGINT)
    after_signal = []
    with pytest.raises(KeyboardInterrupt):
        with hold_signals():
            _signal_self(signal.SIGINT)
            after_signal.append("went on")
    assert after_signal == ["went on"]
    assert signal.getsignal(signal.SIGINT) is before


def test_sigterm_is_held_and_handed_to_its_own_handler(sigterm_raises: None) -> None:
    """A held SIGTERM comes out as the command line's SignalInterrupt (exit 143's source)."""
    with pytest.raises(SignalInterrupt) as caught:
        with hold_signals():
            _signal_self(signal.SIGTERM)
    assert caught.value.name == "SIGTERM"


def test_not_held_until_hold_from_here() -> None:
    """With ``held=False`` a signal acts at once; after ``hold_from_here`` it waits."""
    with pytest.raises(KeyboardInterrupt):
        with hold_signals(held=False):
            _signal_self(signal.SIGINT)
            pytest.fail("the signal did not act at once")  # pragma: no cover
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with hold_signals(held=False):
            hold_from_here()
            _signal_self(signal.SIGINT)
            reached.append("end of the held region")
    assert reached == ["end of the held region"]


def test_interruptible_region_acts_at_once_and_hands_on_a_held_signal() -> None:
    """Inside a hold, an interruptible region stops at once; a signal held before it as well."""
    with hold_signals():
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                _signal_self(signal.SIGINT)
                pytest.fail("the signal did not act at once")  # pragma: no cover
        _signal_self(signal.SIGINT)  # held
        with pytest.raises(KeyboardInterrupt):
            with interruptible():  # hands the held one on as it starts
                pytest.fail("the held signal was not handed on")  # pragma: no cover


def test_a_second_signal_acts_at_once() -> None:
    """While one signal is held, the next is handed on at once (the way out of a long write)."""
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with hold_signals():
            _signal_self(signal.SIGINT)
            steps.append("held")
            _signal_self(signal.SIGINT)
            steps.append("not reached")
    assert steps == ["held"]


def test_the_notice_is_written_when_a_signal_is_held(capfd: pytest.CaptureFixture[str]) -> None:
    """The notice names the signal, once, on standard error, at the moment it is held."""
    with pytest.raises(KeyboardInterrupt):
        with hold_signals("held {signal} here"):
            _signal_self(signal.SIGINT)
            assert capfd.readouterr().err == "held SIGINT here\n"


def test_an_exception_leaving_the_hold_goes_on_and_the_handlers_come_back() -> None:
    """An error inside the hold comes out (the held signal is dropped); handlers restored."""
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(OSError, match="disk full"):
        with hold_signals():
            _signal_self(signal.SIGINT)
            raise OSError("disk full")
    assert signal.getsignal(signal.SIGINT) is before


def test_an_ignored_signal_stays_ignored() -> None:
    """A signal the process ignores (SIG_IGN) is not taken over by a hold."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with hold_signals():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            _signal_self(signal.SIGINT)  # ignored: nothing held, nothing raised after
    finally:
        signal.signal(signal.SIGINT, previous)


def test_outside_the_main_thread_nothing_changes() -> None:
    """In another thread a hold installs nothing and the functions do nothing, without error."""
    seen: list[Any] = []

    def work() -> None:
        with hold_signals():
            seen.append(signal.getsignal(signal.SIGINT))
            hold_from_here()
            with interruptible():
                seen.append("ran")

    before = signal.getsignal(signal.SIGINT)
    thread = threading.Thread(target=work)
    thread.start()
    thread.join()
    assert seen == [before, "ran"]


class _SignallingController(SPIDController):
    """SP-ID whose ``estimates_many`` sends ``signum`` to this process on its first call.

    ``estimates_many`` runs only while the record is made: in the sampled mode when its rows
    are copied into the record (after the last sample), in the continuous mode in each
    recording batch.
    """

    signum: int = signal.SIGINT
    sent = False

    def estimates_many(self, states: np.ndarray) -> Any:
        if not self.sent:
            type(self).sent = True
            _signal_self(self.signum)
        return super().estimates_many(states)


def _signalling_controller() -> SPIDController:
    base = paper.controller(1)
    base.__class__ = type("Signalling", (_SignallingController,), {"sent": False})
    return base


def test_sampled_rows_are_stored_whole_when_a_signal_comes_while_storing() -> None:
    """Sampled mode: SIGINT while its rows are stored waits; the run returns them all.

    Under the command line's hold (``held=False``), the result is the complete record (to
    the horizon, not truncated) and the interrupt comes out when the hold ends.
    """
    controller = _signalling_controller()
    settings = SimulationSettings(mode="sampled", backend="python")
    results = []
    with pytest.raises(KeyboardInterrupt):
        with hold_signals(held=False):
            results.append(
                run_closed_loop(paper.plant(), controller, paper.initial_joints(), 0.05, settings)
            )
    (result,) = results
    assert not result.truncated and result.t[-1] == pytest.approx(0.05)
    assert result.t.size == 51


def test_continuous_recording_stops_at_once_with_the_batches_done() -> None:
    """Continuous mode: SIGINT while recording stops the recording at once, even under a hold.

    The run raises SimulationInterruptedError with the batches recorded before the signal
    (here none: it came in the first batch), so Ctrl-C is never left waiting on a long
    recording.
    """
    controller = _signalling_controller()
    settings = SimulationSettings(backend="python")
    with hold_signals(held=False):
        with pytest.raises(SimulationInterruptedError) as caught:
            run_closed_loop(paper.plant(), controller, paper.initial_joints(), 0.05, settings)
    result = caught.value.result
    assert result is not None and result.truncated and result.interrupted
    assert result.t.size == 0
