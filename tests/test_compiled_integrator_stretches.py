"""How often the kernel's integrator returns to Python (rled_control.compiled.integrate).

A stretch of the kernel's integration ends at the next 1 % of the horizon only when the
progress bar can show it: with ``progress=False`` (sweeps, benchmarks) it runs
:data:`~rled_control.compiled.integrate.MAX_STEPS` steps (or to a crawl's restart) before
Python sees it again, and the run is the same to the bit, since a stretch's end does not change
the solver's steps.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.compiled import build, integrate
from rled_control.errors import CompiledBackendUnavailableError
from rled_control.results.result import SimulationResult
from rled_control.scenario import load_scenario
from rled_control.simulation import continuous
from rled_control.simulation.run import run_closed_loop

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module", autouse=True)
def kernel() -> None:
    """The kernel, built or loaded; skipped (failed under CI) without a C++ toolchain."""
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        if os.environ.get("CI"):
            pytest.fail(f"the compiled kernel must be tested under CI: {error.reason}")
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    build.load_kernel()


def counted_run(progress: bool | None, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, ...]:
    """Paper case 1 for 2 s with the kernel's integrator: (result, stretches, steps, crawls).

    ``crawls``: the returns for a crawl (each asks whether to restart at a projection bound).
    """
    stretches, crawls, steps = [0], [0], [0]
    original_state, original_start = integrate.KernelSolver.state, integrate.KernelSolver.start
    original_restart = continuous.restart_on_a_bound

    def state(self: integrate.KernelSolver) -> tuple[float, float, int, int, int, int]:
        values = original_state(self)
        stretches[0] += 1
        steps[0] = max(steps[0], values[3])
        return values

    def start(self: integrate.KernelSolver, t0: float, x: np.ndarray) -> integrate.KernelSolver:
        stretches[0] -= 1  # start's own state() is no stretch
        return original_start(self, t0, x)

    def restart_on_a_bound(*args: Any) -> Any:
        crawls[0] += 1
        return original_restart(*args)

    monkeypatch.setattr(integrate.KernelSolver, "state", state)
    monkeypatch.setattr(integrate.KernelSolver, "start", start)
    monkeypatch.setattr(continuous, "restart_on_a_bound", restart_on_a_bound)
    resolved = load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()
    settings = dataclasses.replace(resolved.simulation, backend="compiled", integrator="compiled")
    result: SimulationResult = run_closed_loop(
        resolved.plant(), resolved.controller(), resolved.q0, 2.0, settings, progress=progress
    )
    monkeypatch.undo()
    return result, stretches[0], steps[0], crawls[0]


def test_a_hidden_progress_bar_lets_the_kernel_run_whole_stretches(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """progress=False: at most one return per MAX_STEPS steps and per crawl, same record.

    With the bar shown (progress=True) the stretches end at every 1 % of the horizon (100 or
    more returns); hidden, the integration returns only for its step budget and its crawl
    restarts, and gives the same record to the bit.
    """
    shown, shown_stretches, _, _ = counted_run(True, monkeypatch)
    hidden, hidden_stretches, steps, crawls = counted_run(False, monkeypatch)
    assert shown_stretches >= 100
    assert hidden_stretches <= math.ceil(steps / integrate.MAX_STEPS) + crawls + 1
    assert hidden_stretches < shown_stretches / 2
    for name in ("t", "q", "qd", "I", "I_d", "u", "X"):
        assert np.array_equal(getattr(hidden, name), getattr(shown, name)), name
