"""The continuous mode integrated inside the kernel (rled_control.compiled.integrate) against SciPy.

The kernel's integrator is SciPy's BDF ported to C++; it stands for BDF, Radau and LSODA at
the run's tolerances. It agrees with SciPy's solver (on the same compiled right-hand side,
``integrator: scipy``) at the tolerance, not to the bit: the same outcome (reached, reason),
final errors within a tolerance-scaled bound, and every stop of the loop kept (divergence with
the partial record, the evaluation and wall-time budgets, Ctrl-C in a real child process).
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.compiled import build
from rled_control.design.from_arm import scenario_from_arm, start_configuration
from rled_control.errors import (
    CompiledBackendUnavailableError,
    InvalidParameterError,
    SimulationDivergedError,
    SimulationStalledError,
)
from rled_control.integration.settings import SimulationSettings
from rled_control.results.result import SimulationResult
from rled_control.results.summary import summarize
from rled_control.scenario import ResolvedScenario, load_scenario
from rled_control.simulation import continuous
from rled_control.simulation.run import run_closed_loop

REPO = Path(__file__).resolve().parent.parent
#: A global error of a few times the local tolerance is what an adaptive solver delivers;
#: the two integrators' final errors may each be off by that much.
GLOBAL_FACTOR = 10.0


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


@pytest.fixture(scope="module")
def paper() -> ResolvedScenario:
    """Paper case 1 (LSODA at rtol 1e-8, atol 1e-10)."""
    return load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()


@pytest.fixture(scope="module")
def panda() -> ResolvedScenario:
    """The any-arm default on the Panda (BDF at 1e-6, barrier, stops, composite term)."""
    arm = ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp")
    q0 = start_configuration(arm)
    target = arm.position(np.clip(q0 + 0.25, arm.lower_limits, arm.upper_limits))
    scenario = scenario_from_arm(
        arm, target, q0=q0, kinematic_error=0.2, actuator_error=0.3, seed=0, horizon=5.0
    )
    return scenario.resolve()


def run(
    resolved: ResolvedScenario, integrator: str, horizon: float | None = None, **changes: Any
) -> SimulationResult:
    """``resolved`` on the compiled backend with ``integrator`` and ``changes``."""
    settings = dataclasses.replace(
        resolved.simulation, backend="compiled", integrator=integrator, **changes
    )
    return run_closed_loop(
        resolved.plant(),
        resolved.controller(),
        resolved.q0,
        resolved.scenario.horizon if horizon is None else horizon,
        settings,
        progress=False,
    )


def tolerance_bound(result: SimulationResult, settings: SimulationSettings) -> float:
    """GLOBAL_FACTOR × (rtol × the largest |X| + atol): the final-error agreement asked for."""
    return GLOBAL_FACTOR * (settings.rtol * float(np.max(np.abs(result.X))) + settings.atol)


@pytest.mark.parametrize("case", ["paper", "panda"])
def test_the_kernel_integrator_agrees_with_scipy_at_the_tolerance(
    case: str, request: pytest.FixtureRequest
) -> None:
    """Same outcome (reached, reason) and final X within the tolerance-scaled bound.

    Paper case 1 (LSODA in SciPy, the kernel's BDF for it) and the Panda's any-arm default
    (BDF in both); each record says which integrator ran.
    """
    resolved: ResolvedScenario = request.getfixturevalue(case)
    reference = run(resolved, "scipy")
    kernel = run(resolved, "compiled")
    assert reference.record.backend is not None and kernel.record.backend is not None
    assert reference.record.backend.integrator == f"scipy {resolved.simulation.method}"
    assert kernel.record.backend.integrator == "kernel BDF"
    first, second = summarize(reference), summarize(kernel)
    assert (second.reached, second.reason) == (first.reached, first.reason)
    assert kernel.t.size == reference.t.size
    bound = tolerance_bound(reference, resolved.simulation)
    assert float(np.max(np.abs(kernel.X[-1] - reference.X[-1]))) <= bound
    assert float(np.max(np.abs(kernel.X - reference.X))) <= bound  # along the whole run


def test_auto_takes_the_kernel_integrator_for_the_stiff_methods_only(
    paper: ResolvedScenario,
) -> None:
    """``integrator: auto`` integrates LSODA/BDF/Radau in the kernel, RK45 with SciPy."""
    stiff = run(paper, "auto", 0.05)
    explicit = run(paper, "auto", 0.05, method="RK45", rtol=1e-6, atol=1e-8)
    assert stiff.record.backend is not None and explicit.record.backend is not None
    assert stiff.record.backend.integrator == "kernel BDF"
    assert explicit.record.backend.integrator == "scipy RK45"


def test_a_compiled_integrator_it_does_not_implement_is_refused() -> None:
    """``integrator: compiled`` with RK45 or on the Python backend: an error naming both."""
    with pytest.raises(InvalidParameterError, match="RK45"):
        SimulationSettings(method="RK45", integrator="compiled")
    with pytest.raises(InvalidParameterError, match="backend"):
        SimulationSettings(backend="python", integrator="compiled")
    with pytest.raises(InvalidParameterError, match="integrator"):
        SimulationSettings(integrator="odeint")


def test_divergence_stops_at_about_the_same_time_with_the_partial_record(
    paper: ResolvedScenario,
) -> None:
    """A joint-velocity bound crossed early: both stop for it, within one output period.

    The bound is 0.9 × the free run's peak |q̇|; the records are truncated and agree where
    both have samples, at the tolerance.
    """
    free = run(paper, "scipy", 2.0)
    bound = 0.9 * float(np.max(np.abs(free.qd)))
    caught = []
    for integrator in ("scipy", "compiled"):
        with pytest.raises(SimulationDivergedError) as error:
            run(paper, integrator, 2.0, max_joint_velocity=bound)
        caught.append(error.value)
    reference, kernel = caught
    assert "max_joint_velocity" in str(kernel) and "max_joint_velocity" in str(reference)
    assert kernel.result.record.backend.integrator == "kernel BDF"
    assert abs(kernel.time - reference.time) < 1e-3
    assert kernel.result.truncated and kernel.result.t.size > 10
    count = min(kernel.result.t.size, reference.result.t.size)
    assert abs(kernel.result.t.size - reference.result.t.size) <= 1
    difference = np.abs(kernel.result.X[:count] - reference.result.X[:count])
    assert float(np.max(difference)) <= tolerance_bound(reference.result, paper.simulation)


def test_the_evaluation_budget_stalls_the_kernel_integrator(
    paper: ResolvedScenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A budget of 500 + 1/s evaluations: stalled just past 500, with the message and record."""
    monkeypatch.setattr(continuous, "STALL_BASE_EVALUATIONS", 500)
    with pytest.raises(SimulationStalledError) as error:
        run(paper, "compiled", 10.0, max_evaluations_per_second=1.0)
    stalled = error.value
    assert "right-hand-side evaluations" in str(stalled) and "budget 500 + 1/s" in str(stalled)
    count = int(str(stalled).split(" right-hand-side")[0].split()[-1])
    assert 500 < count < 500 + 200  # stopped within one step of the budget (one Jacobian)
    assert stalled.result.truncated and 0 < stalled.time < 10.0
    assert stalled.result.record.backend.integrator == "kernel BDF"


def test_the_wall_time_budget_stalls_the_kernel_integrator(paper: ResolvedScenario) -> None:
    """Past ``max_wall_time`` the kernel's integration stops as stalled, its record kept."""
    with pytest.raises(SimulationStalledError) as error:
        run(paper, "compiled", 10.0, max_wall_time=1e-9)
    assert "max_wall_time" in str(error.value)
    assert error.value.result.truncated and error.value.time < 10.0


CHILD = textwrap.dedent(
    """
    import dataclasses, json, sys
    from rled_control.errors import SimulationInterruptedError
    from rled_control.scenario import load_scenario
    from rled_control.simulation.run import run_closed_loop
    resolved = load_scenario(sys.argv[1]).resolve()
    settings = dataclasses.replace(
        resolved.simulation,
        backend="compiled",
        integrator="compiled",
        output_rate=10.0,
        max_step=2e-3,
    )
    plant, controller = resolved.plant(), resolved.controller()
    print("integrating", flush=True)
    try:
        run_closed_loop(plant, controller, resolved.q0, 1000.0, settings, progress=False)
        print(json.dumps({"finished": True}), flush=True)
    except SimulationInterruptedError as error:
        result = error.result
        print(json.dumps({"time": error.time, "rows": int(result.t.size),
                          "integrator": result.record.backend.integrator}), flush=True)
    """
)


@pytest.mark.slow
def test_ctrl_c_stops_the_kernel_integration_with_the_record_so_far() -> None:
    """SIGINT to a real child inside a long kernel integration: it stops soon, record kept.

    The child integrates paper case 1 over 1,000 s in steps of at most 2 ms (twice the crawl
    threshold, so the kernel runs whole stretches: 500,000 steps, several seconds); the signal
    comes 1 s after it starts integrating; it must end within 2 s with an interrupted record
    of the samples up to then.
    """
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(REPO / "configs" / "paper_case1.yaml")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "integrating"
        time.sleep(1.0)
        signalled = time.perf_counter()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=30)
        latency = time.perf_counter() - signalled
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    report = json.loads(out.strip().splitlines()[-1])
    assert "time" in report, (out, err)
    assert report["integrator"] == "kernel BDF"
    assert 0.0 < report["time"] < 1000.0
    assert report["rows"] >= 2 and report["rows"] == pytest.approx(report["time"] * 10 + 1, abs=2)
    assert latency < 2.0
