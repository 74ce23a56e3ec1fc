"""The compiled closed loop (rled_control.compiled) against the Python path.

Each test runs the same scenario on both paths (``SimulationSettings.backend``) and compares
the records, or checks that the automatic choice falls back to the Python path with its
reason when the kernel cannot run. Tolerances: sampled mode follows the Python loop operation
by operation (fixed-step RK4, forward Euler), so the records agree to round-off (1e-12
relative); in continuous mode SciPy's adaptive solver amplifies a round-off difference of the
right-hand side as it would a one-ulp change of q(0): LSODA's step and order decisions
switch on thresholds, so a 1e-16 change moves them (measured on paper case 1: compiled against
Python 9.5e-10 in q and 3.3e-8 in q̇ at the configured rtol 1e-8; the Python path against
itself with q(0) moved by one ulp 1.0e-9 and 3.5e-8; both scale with the tolerance). So the
continuous runs are compared at rtol 1e-11, atol 1e-13, where both are accurate to far below
the 1e-9 they must agree to.
"""

from __future__ import annotations

import dataclasses
import os
import signal
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.commands.signals import stop_on_sigterm
from rled_control.compiled import build
from rled_control.compiled.loop import CompiledLoop
from rled_control.design.from_arm import scenario_from_arm, start_configuration
from rled_control.errors import (
    CompiledBackendUnavailableError,
    ConfigError,
    SimulationDivergedError,
    SimulationInterruptedError,
    SimulationStalledError,
)
from rled_control.integration.settings import MeasurementNoise
from rled_control.plant.camera import Camera
from rled_control.results.record import BackendRecord
from rled_control.results.result import SimulationResult
from rled_control.results.summary import summarize
from rled_control.scenario import ResolvedScenario, Scenario, load_scenario, scenario_for
from rled_control.simulation import continuous
from rled_control.simulation.run import run_closed_loop
from tests.browser import in_ci

REPO = Path(__file__).resolve().parent.parent
SERIES = ("t", "q", "qd", "I", "I_d", "u", "X", "theta_J", "theta_K", "theta_L", "theta_KE")
TIGHT = {"rtol": 1e-11, "atol": 1e-13}  # continuous-mode comparisons (module docstring)


def paper(case: int) -> ResolvedScenario:
    """The paper's case ``case`` as configured (configs/paper_case<case>.yaml)."""
    return load_scenario(REPO / "configs" / f"paper_case{case}.yaml").resolve()


def panda(mode: str, horizon: float) -> ResolvedScenario:
    """A default-rule Panda scenario: composite term, joint-limit barrier and hard stops on."""
    arm = ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp")
    q0 = start_configuration(arm)
    target = arm.position(np.clip(q0 + 0.25, arm.lower_limits, arm.upper_limits))
    scenario = scenario_from_arm(
        arm,
        target,
        q0=q0,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=0,
        horizon=horizon,
        mode=mode,
    )
    return scenario.resolve()


def run(
    resolved: ResolvedScenario, backend: str, horizon: float | None = None, **changes: Any
) -> SimulationResult:
    """``resolved`` on ``backend`` with its settings changed by ``changes``.

    SciPy integrates the continuous mode on both backends (``integrator: scipy``) unless
    ``changes`` say otherwise: these tests compare the compiled right-hand side with the
    Python one to round-off; the kernel's own integrator is tested against SciPy at the
    tolerance in tests/test_compiled_integrator.py.
    """
    changes.setdefault("integrator", "scipy")
    settings = dataclasses.replace(resolved.simulation, backend=backend, **changes)
    return run_closed_loop(
        resolved.plant(),
        resolved.controller(),
        resolved.q0,
        resolved.scenario.horizon if horizon is None else horizon,
        settings,
        progress=False,
    )


def largest_difference(a: SimulationResult, b: SimulationResult) -> float:
    """The largest difference of the two records' series, relative to each series' peak."""
    worst = 0.0
    for name in SERIES:
        first, second = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        if first.shape != second.shape:
            return float("inf")
        scale = max(float(np.max(np.abs(first), initial=0.0)), 1e-300)
        worst = max(worst, float(np.max(np.abs(first - second), initial=0.0)) / scale)
    return worst


@pytest.fixture(scope="module")
def kernel() -> None:
    """The kernel, built or loaded; the test is skipped on a machine without a C++ toolchain.

    Only a missing toolchain skips (its reason is shown), and under CI (``$CI`` set) it fails
    instead, as the browser tests do: CI installs ``g++`` and the Eigen headers come with the
    package (``cmeel-eigen``). Where there is a toolchain, a kernel that does not build fails
    the tests that need it.
    """
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        if in_ci():
            pytest.fail(f"the compiled kernel must be tested under CI: {error.reason}")
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    build.load_kernel()


# ----------------------------------------------------------------------------- equality


@pytest.mark.usefixtures("kernel")
@pytest.mark.parametrize("case", [1, 2])
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_paper_cases_give_the_same_trajectories(case: int, mode: str) -> None:
    """Paper cases 1 and 2, 10 s: the compiled and the Python records agree to 1e-9.

    Sampled mode at the configured 1 kHz and to 1e-12 (round-off); continuous mode at rtol
    1e-11 (module docstring). The compiled run says it was compiled, the Python run that it
    was asked for.
    """
    changes = TIGHT if mode == "continuous" else {}
    resolved = paper(case)
    python = run(resolved, "python", mode=mode, **changes)
    compiled = run(resolved, "compiled", mode=mode, **changes)
    assert python.record.backend is not None and python.record.backend.name == "python"
    assert compiled.record.backend is not None and compiled.record.backend.name == "compiled"
    assert compiled.t.size == python.t.size == 10_001
    assert largest_difference(python, compiled) <= (1e-9 if mode == "continuous" else 1e-12)


@pytest.mark.usefixtures("kernel")
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_panda_with_composite_term_barrier_and_stops_gives_the_same_trajectories(
    mode: str,
) -> None:
    """A Panda run, 4 s, with Γ > 0, the joint-limit barrier and the stops: agreement ≤ 1e-9.

    The scenario's features are checked to be on, so that the kernel computes them.
    """
    resolved = panda(mode, 4.0)
    controller, plant = resolved.controller(), resolved.plant()
    assert controller.desired_current_law.composite and controller.limit_avoidance is not None
    assert plant.stops is not None
    changes = TIGHT if mode == "continuous" else {}
    python = run(resolved, "python", **changes)
    compiled = run(resolved, "compiled", **changes)
    assert compiled.record.backend is not None and compiled.record.backend.name == "compiled"
    assert largest_difference(python, compiled) <= (1e-9 if mode == "continuous" else 1e-12)


@pytest.mark.usefixtures("kernel")
def test_noise_and_an_active_voltage_limit_give_the_same_sampled_run() -> None:
    """Sampled paper case 1 with measurement noise and a voltage limit that clips: equal.

    The limit is set below the unlimited run's peak |u|, so the clip is active; the noise
    draws are the same in both paths (one row of m + n per sample).
    """
    resolved = paper(1)
    noise = MeasurementNoise(position_std=1e-4, velocity_std=1e-3, seed=5)
    free = run(resolved, "python", 2.0, mode="sampled")
    limit = 0.5 * float(np.max(np.abs(free.u)))
    actuators = dataclasses.replace(resolved.actuators, voltage_limit=limit)
    limited = dataclasses.replace(resolved, actuators=actuators)
    python = run(limited, "python", 2.0, mode="sampled", noise=noise)
    compiled = run(limited, "compiled", 2.0, mode="sampled", noise=noise)
    assert compiled.record.backend is not None and compiled.record.backend.name == "compiled"
    assert np.max(np.abs(python.u)) == pytest.approx(limit)  # the clip acted
    assert largest_difference(python, compiled) <= 1e-12


def with_tight_kinematic_bounds(resolved: ResolvedScenario) -> ResolvedScenario:
    """Paper case 1 with θ̂_J(0) = θ_J in a box of ±12 % around it (``uncertainty``'s rule).

    θ̂_J reaches the box's lower bound on tip_joint.x at about 0.9 s and slides along it.
    """
    data = resolved.scenario.model_dump()
    names = list(resolved.regressor.names)
    truth = np.array([0.4318, 0.6050050807568877, 0.1])  # the URDF's θ_J [m]
    controller = dict(data["controller"])
    estimates, bounds = dict(controller["estimates"]), dict(controller["bounds"])
    estimates["theta_J"] = dict(zip(names, truth.tolist(), strict=True))
    bounds["theta_J_min"] = dict(zip(names, (0.88 * truth).tolist(), strict=True))
    bounds["theta_J_max"] = dict(zip(names, (1.12 * truth).tolist(), strict=True))
    data["controller"] = {**controller, "estimates": estimates, "bounds": bounds}
    return Scenario.from_dict(data).resolve()


@pytest.mark.usefixtures("kernel")
def test_the_projections_act_alike_in_a_sampled_run() -> None:
    """θ̂_J held on a bound by Φ₁ (14) and the discrete projection: the sampled runs agree.

    The record shows θ̂_J on its lower bound for half a second or more (the projection
    acts), and the compiled and Python records agree to 1e-12.
    """
    resolved = with_tight_kinematic_bounds(paper(1))
    python = run(resolved, "python", 2.0, mode="sampled")
    compiled = run(resolved, "compiled", 2.0, mode="sampled")
    lower = resolved.controller().bounds.theta_J_min
    on_bound = np.isclose(python.estimates["theta_J"], lower, rtol=0.0, atol=1e-12)
    assert np.count_nonzero(on_bound.any(axis=1)) >= 500  # samples on the bound
    assert compiled.record.backend is not None and compiled.record.backend.name == "compiled"
    assert largest_difference(python, compiled) <= 1e-12


# ----------------------------------------------------------------------------- selection


@pytest.fixture(scope="module")
def case1() -> ResolvedScenario:
    """Paper case 1, resolved while the compilers are there (its regressor is compiled)."""
    return paper(1)


@pytest.fixture
def no_compiler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """A machine without compilers: an empty PATH, no $CXX or $CC, empty caches."""
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CXX", raising=False)
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("RLED_CONTROL_CACHE", str(tmp_path / "cache"))
    build.toolchain.cache_clear()
    yield
    build.toolchain.cache_clear()


@pytest.mark.filterwarnings("ignore:C backend unavailable")  # the summary's own regressor
def test_without_a_cxx_compiler_the_python_path_runs_and_the_summary_says_why(
    case1: ResolvedScenario, no_compiler: None
) -> None:
    """No C++ compiler: ``auto`` runs the Python path, the summary names it and the reason.

    ``compiled`` then raises CompiledBackendUnavailableError with the same reason; the
    Python path's record equals a run asked for the Python path.
    """
    resolved = case1
    result = run(resolved, "auto", 1.0, mode="sampled")
    summary = summarize(result).to_dict()
    assert summary["backend"] == "python"
    assert "no C++ compiler" in summary["backend_reason"]
    with pytest.raises(CompiledBackendUnavailableError, match="no C\\+\\+ compiler"):
        run(resolved, "compiled", 1.0, mode="sampled")
    assert largest_difference(result, run(resolved, "python", 1.0, mode="sampled")) == 0.0


def test_without_any_compiler_the_regressor_is_python_and_so_is_the_loop(
    no_compiler: None,
) -> None:
    """No compilers at all (a scenario resolved there): the Python path, the regressor's why.

    The regressor falls back to its Python backend (with its warning), and the loop says
    that the kernel has no C functions to call.
    """
    with pytest.warns(UserWarning, match="Python backend"):
        resolved = paper(1)
    result = run(resolved, "auto", 0.2, mode="sampled")
    assert summarize(result).to_dict()["backend"] == "python"
    assert "the regressor evaluates in Python" in summarize(result).to_dict()["backend_reason"]


@pytest.mark.usefixtures("kernel")
def test_auto_takes_the_compiled_loop_and_says_so(tmp_path: Path) -> None:
    """With a compiler, ``auto`` (the default) computes the run in the kernel.

    The record says so, and keeps saying so once saved and loaded.
    """
    result = run(paper(1), "auto", 0.5)
    assert summarize(result).to_dict()["backend"] == "compiled"
    assert "self-test agreement" in summarize(result).to_dict()["backend_reason"]
    loaded = SimulationResult.load(result.save(tmp_path / "run.npz"))
    assert loaded.record.backend == result.record.backend


def test_a_scenario_names_its_backend_and_a_wrong_one_is_refused() -> None:
    """``simulation.backend: python`` in a scenario runs the Python path, and says it was asked.

    An unknown value is a ConfigError naming ``simulation.backend`` and the valid values.
    """
    data = paper(1).scenario.model_dump()
    data["simulation"] = {**data["simulation"], "backend": "python", "mode": "sampled"}
    resolved = Scenario.from_dict(data).resolve()
    result = run_closed_loop(
        resolved.plant(), resolved.controller(), resolved.q0, 0.1, resolved.simulation,
        progress=False,
    )  # fmt: skip
    assert result.record.backend == BackendRecord("python", "requested (backend: python)")
    data["simulation"]["backend"] = "fortran"
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data)
    assert caught.value.path == "simulation.backend"
    assert "compiled" in caught.value.message and "python" in caught.value.message


def _replaced_step(resolved: ResolvedScenario) -> Any:
    controller = resolved.controller()
    step = controller.step
    controller.step = lambda *args: step(*args)  # type: ignore[method-assign]
    return controller


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (lambda r: (r.controller(), {"camera": Camera(rate=100.0)}), "camera"),
        (lambda r: (_replaced_step(r), {}), "replaced on the instance"),
    ],
)
def test_what_the_kernel_does_not_implement_runs_on_the_python_path(
    change: Callable[[ResolvedScenario], tuple[Any, dict[str, Any]]], reason: str
) -> None:
    """A camera, or a controller method replaced on the instance: Python path, with why."""
    resolved = paper(1)
    controller, changes = change(resolved)
    settings = dataclasses.replace(resolved.simulation, mode="sampled", **changes)
    result = run_closed_loop(
        resolved.plant(), controller, resolved.q0, 0.2, settings, progress=False
    )
    assert result.record.backend is not None and result.record.backend.name == "python"
    assert reason in result.record.backend.reason


def test_a_baseline_controller_runs_on_the_python_path() -> None:
    """The baselines have no kernel: ``auto`` runs them in Python and names the controller."""
    scenario = load_scenario(REPO / "configs" / "paper_case1.yaml")
    resolved = scenario_for(scenario, "ta_pd").resolve()
    result = run(resolved, "auto", 0.2)
    assert result.record.backend is not None and result.record.backend.name == "python"
    assert "no compiled kernel" in result.record.backend.reason


# ----------------------------------------------------------------------------- safety


@pytest.mark.usefixtures("kernel")
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_divergence_stops_both_paths_at_the_same_point_with_the_partial_record(
    mode: str,
) -> None:
    """A joint-velocity bound the run crosses: the same error and partial record.

    The bound is 0.9 × the run's peak |q̇| (Python path), crossed after some 25 output
    samples. Sampled: the same sample; continuous: the same time within one output period
    (the solver's steps, module docstring) and the records' common start agrees.
    """
    changes = TIGHT if mode == "continuous" else {}
    resolved = paper(1)
    free = run(resolved, "python", 2.0, mode=mode, **changes)
    bound = 0.9 * float(np.max(np.abs(free.qd)))
    caught = []
    for backend in ("python", "compiled"):
        with pytest.raises(SimulationDivergedError) as error:
            run(resolved, backend, 2.0, mode=mode, max_joint_velocity=bound, **changes)
        caught.append(error.value)
    python, compiled = caught
    assert compiled.result.record.backend.name == "compiled"
    assert "max_joint_velocity" in str(compiled) and "max_joint_velocity" in str(python)
    assert compiled.result.truncated and compiled.result.t.size > 10
    if mode == "sampled":
        assert compiled.time == python.time
        assert largest_difference(python.result, compiled.result) <= 1e-12
    else:
        assert abs(compiled.time - python.time) < 1e-3
        count = min(python.result.t.size, compiled.result.t.size) - 1
        for name in SERIES:
            first = getattr(python.result, name)[:count]
            second = getattr(compiled.result, name)[:count]
            scale = float(np.max(np.abs(first)))
            assert float(np.max(np.abs(first - second))) <= 1e-9 * scale, name


@pytest.mark.usefixtures("kernel")
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_wall_time_budget_stops_the_compiled_run_with_its_record(mode: str) -> None:
    """Past ``max_wall_time`` the compiled run stops as stalled, its record kept."""
    with pytest.raises(SimulationStalledError) as error:
        run(paper(1), "compiled", 10.0, mode=mode, max_wall_time=1e-9)
    stalled = error.value
    assert "max_wall_time" in str(stalled)
    assert stalled.result.truncated and 0 < stalled.result.t.size and stalled.time < 10.0
    assert stalled.result.record.backend.name == "compiled"


@pytest.mark.usefixtures("kernel")
def test_the_evaluation_budget_stops_the_compiled_run_like_the_python_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Continuous mode, a budget of 2,000 + 1/s evaluations: both paths stall, alike.

    The compiled right-hand side is counted as the Python one is: both stop just past
    2,000 evaluations, at times within 2 % of each other (LSODA's steps differ, module
    docstring).
    """
    monkeypatch.setattr(continuous, "STALL_BASE_EVALUATIONS", 2000)
    caught = []
    for backend in ("python", "compiled"):
        with pytest.raises(SimulationStalledError) as error:
            run(paper(1), backend, 10.0, max_evaluations_per_second=1.0, **TIGHT)
        caught.append(error.value)
    python, compiled = caught
    assert compiled.result.record.backend.name == "compiled"
    assert "right-hand-side evaluations" in str(compiled)
    assert compiled.time == pytest.approx(python.time, rel=0.02)


@pytest.mark.usefixtures("kernel")
@pytest.mark.parametrize(("mode", "method"), [("continuous", "rhs"), ("sampled", "sampled")])
def test_an_interrupt_keeps_the_start_of_the_run(
    mode: str, method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A KeyboardInterrupt inside the compiled loop: the partial record is the full run's start.

    The interrupt is raised by the kernel's entry point (the right-hand side, or a stretch
    of samples) on its fifth call, where Ctrl-C's handler runs on the compiled path.
    """
    resolved = paper(1)
    full = run(resolved, "compiled", 2.0, mode=mode)
    real: Callable[..., Any] = getattr(CompiledLoop, method)
    calls = [0]

    def interrupting(self: CompiledLoop, *args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == 5:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(CompiledLoop, method, interrupting)
    with pytest.raises(SimulationInterruptedError) as caught:
        run(resolved, "compiled", 2.0, mode=mode)
    partial = caught.value.result
    assert partial.truncated and partial.interrupted and 0 < partial.t.size < full.t.size
    assert summarize(partial).to_dict()["backend"] == "compiled"
    count = partial.t.size
    for name in SERIES:
        np.testing.assert_array_equal(getattr(partial, name), getattr(full, name)[:count])


@pytest.mark.usefixtures("kernel")
def test_sigterm_during_a_compiled_run_keeps_the_partial_record() -> None:
    """SIGTERM mid-run (sampled), turned into an interrupt as ``rled-control run`` does.

    The signal arrives 0.3 s into a run of 10,000 simulated seconds (some 30 s of wall time
    on the compiled path): the run stops with its partial record and the signal's name.
    """
    resolved = paper(1)
    restore = stop_on_sigterm()
    previous = signal.signal(signal.SIGALRM, lambda *_: os.kill(os.getpid(), signal.SIGTERM))
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(SimulationInterruptedError) as caught:
            run(resolved, "compiled", 10_000.0, mode="sampled", output_rate=10.0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        restore()
    partial = caught.value.result
    assert partial.interrupted and partial.t.size > 0 and partial.t[-1] < 10_000.0
    assert partial.divergence is not None and "SIGTERM" in partial.divergence.reason
