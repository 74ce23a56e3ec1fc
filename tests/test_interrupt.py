"""An interrupted run keeps what it computed (the simulation layer).

A ``KeyboardInterrupt`` raised from inside the loop (here by the controller's own ``step``
after a given number of calls, which is where Ctrl-C lands in practice) must come out as
:class:`SimulationInterruptedError` whose partial record is exactly the first samples of the
same run left alone. (The command line's signals: ``tests/test_cli_signals.py``.)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.controllers import SPIDController
from rled_control.errors import RLEDControlError, SimulationInterruptedError
from rled_control.integration.settings import SimulationSettings
from rled_control.results.diagnosis import diagnose
from rled_control.results.result import Divergence, SimulationResult
from rled_control.results.summary import summarize
from rled_control.simulation import continuous
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper

HORIZON = 0.3  # [s]
SERIES = ("t", "q", "qd", "I", "I_d", "u", "X", "theta_J", "theta_K", "theta_R")


def interrupting(controller: SPIDController, after_calls: int) -> SPIDController:
    """``controller`` whose ``step`` raises KeyboardInterrupt on call number ``after_calls``."""
    real_step: Callable[..., Any] = controller.step
    calls = [0]

    def step(*args: Any) -> Any:
        calls[0] += 1
        if calls[0] == after_calls:
            raise KeyboardInterrupt
        return real_step(*args)

    controller.step = step  # type: ignore[method-assign]
    return controller


def run(mode: str, controller: SPIDController) -> SimulationResult:
    """The paper's case 1 for HORIZON seconds in ``mode`` (1 kHz output), Python path.

    A controller whose ``step`` is replaced runs on the Python path anyway (the compiled
    loop could not follow the replacement); the interrupts of the compiled path are
    ``tests/test_compiled.py``'s.
    """
    return run_closed_loop(
        paper.plant(),
        controller,
        paper.initial_joints(),
        HORIZON,
        SimulationSettings(mode=mode, backend="python"),
        progress=False,
    )


@pytest.fixture(scope="module")
def full_runs() -> dict[str, SimulationResult]:
    """The uninterrupted runs, one per mode (Python path, like the interrupted ones)."""
    return {mode: run(mode, paper.controller(1)) for mode in ("continuous", "sampled")}


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("after_calls", [150, 280])
def test_interrupted_record_is_the_start_of_the_uninterrupted_one(
    mode: str, after_calls: int, full_runs: dict[str, SimulationResult]
) -> None:
    """The partial record equals the first samples of the full run, and says when it stopped.

    The error is a KeyboardInterrupt and an RLEDControlError; its result is truncated, its
    divergence is an interrupt at ``error.time`` (the summary's ``interrupted`` and the
    diagnosis agree), and it ends at the last output time at or before ``error.time`` (within
    one output period of it).
    """
    with pytest.raises(SimulationInterruptedError) as caught:
        run(mode, interrupting(paper.controller(1), after_calls))
    error = caught.value
    assert isinstance(error, KeyboardInterrupt) and isinstance(error, RLEDControlError)
    partial, full = error.result, full_runs[mode]
    assert isinstance(partial, SimulationResult) and partial.truncated
    assert 0.0 < partial.t[-1] <= error.time < partial.t[-1] + 1e-3 + 1e-12
    assert partial.t.size < full.t.size
    assert partial.divergence == Divergence(error.time, "interrupted (KeyboardInterrupt)")
    assert partial.divergence.kind == "interrupted" and partial.interrupted
    summary = summarize(partial).to_dict()
    assert summary["interrupted"] == {"time": error.time}
    assert summary["reason"] == "interrupted" and summary["reached"] is False
    assert diagnose(partial).reason == "interrupted"
    count = partial.t.size
    for name in SERIES:
        np.testing.assert_allclose(
            getattr(partial, name), getattr(full, name)[:count], rtol=1e-9, atol=1e-12
        )
    n = partial.q.shape[1]
    state = np.asarray(error.state)
    assert np.all(np.isfinite(state)) and state.size > 3 * n
    if mode == "sampled":  # the state is the last recorded sample's
        np.testing.assert_array_equal(state[:n], partial.q[-1])
        np.testing.assert_array_equal(state[2 * n : 3 * n], partial.I[-1])


def test_interrupted_record_round_trips_through_a_file(tmp_path: Path) -> None:
    """The partial record saves and loads with its truncated flag and interrupt time."""
    with pytest.raises(SimulationInterruptedError) as caught:
        run("sampled", interrupting(paper.controller(1), 100))
    loaded = SimulationResult.load(caught.value.result.save(tmp_path / "partial.npz"))
    assert loaded.truncated and loaded.interrupted
    assert loaded.divergence == caught.value.result.divergence
    assert summarize(loaded).to_dict()["interrupted"] == {"time": pytest.approx(caught.value.time)}
    np.testing.assert_array_equal(loaded.t, caught.value.result.t)


def test_interrupt_before_the_first_step_gives_the_initial_sample() -> None:
    """An interrupt on the very first controller call gives time 0 and an empty record.

    The empty record still says it was interrupted, at 0 s (summary and diagnosis agree).
    """
    with pytest.raises(SimulationInterruptedError) as caught:
        run("sampled", interrupting(paper.controller(1), 1))
    assert caught.value.time == 0.0
    assert caught.value.result.t.size == 0
    summary = summarize(caught.value.result).to_dict()
    assert summary["interrupted"] == {"time": 0.0} and summary["reason"] == "interrupted"
    assert "the record is empty" in summary["reason_detail"]


def test_interrupt_while_recording_keeps_the_batches_done(
    full_runs: dict[str, SimulationResult], monkeypatch: pytest.MonkeyPatch
) -> None:
    """An interrupt while the continuous mode records its samples keeps the batches done.

    With batches of 100 samples and the interrupt in the third batch's evaluation, the record
    is the full run's first 200 samples and the error's time is the last one's.
    """
    monkeypatch.setattr(continuous, "RECORD_BATCH", 100)
    controller = paper.controller(1)
    real = controller.evaluate_many
    calls = [0]

    def evaluate_many(*args: Any) -> Any:
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return real(*args)

    controller.evaluate_many = evaluate_many  # type: ignore[method-assign]
    with pytest.raises(SimulationInterruptedError) as caught:
        run("continuous", controller)
    partial, full = caught.value.result, full_runs["continuous"]
    assert partial.t.size == 200 and partial.truncated
    assert caught.value.time == partial.t[-1]
    for name in SERIES:
        np.testing.assert_array_equal(getattr(partial, name), getattr(full, name)[:200])
