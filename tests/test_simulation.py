"""Closed-loop simulation: the paper's two cases, the sampled-data loop, divergence, options.

The paper runs (10 s each, DESIGN.md section 3) are simulated once per module and shared.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.controllers import SPIDController, SPIDOutput
from rled_control.controllers.base import Controller, EstimateInfo
from rled_control.errors import InvalidParameterError, SimulationDivergedError
from rled_control.integration.settings import MIN_HORIZON, SimulationSettings
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import Measurement, RLEDPlant
from rled_control.results.result import SimulationResult
from rled_control.results.summary import summarize
from rled_control.simulation.run import MeasurementNoise, run_closed_loop
from tests import spid_setup as paper
from tests.arms import PAPER_URDF


def _run(
    controller: SPIDController, horizon: float = paper.HORIZON, **settings: object
) -> SimulationResult:
    """Run the paper plant with ``controller``; keywords are :class:`SimulationSettings`."""
    return run_closed_loop(
        paper.plant(),
        controller,
        paper.initial_joints(),
        horizon,
        SimulationSettings(**settings),  # type: ignore[arg-type]
        progress=False,
    )


@pytest.fixture(scope="module")
def case_results() -> dict[int, SimulationResult]:
    """The paper's case 1 and case 2, continuous time (LSODA, rtol 1e-8)."""
    return {case: _run(paper.controller(case)) for case in (1, 2)}


@pytest.fixture(scope="module")
def sampled_case1() -> SimulationResult:
    """Case 1 with a 1 kHz digital controller (ZOH voltage, Euler controller state)."""
    return _run(paper.controller(1), mode="sampled", sample_rate=1000.0)


# ------------------------------------------------------------------- the paper's runs


@pytest.mark.parametrize("case", [1, 2])
def test_paper_case_regulates_within_the_paper_tolerances(
    case: int, case_results: dict[int, SimulationResult]
) -> None:
    """The paper cases regulate within the paper tolerances.

    Cases 1 and 2: |e| ≤ 1 mm from t = 5 s on and |e(10 s)| ≤ 0.2 mm; θ̂_J stays inside
    its projection box throughout and θ̂_K > 0 (the summary agrees).
    """
    result = case_results[case]
    norm = result.error_norm
    assert result.t[-1] == pytest.approx(paper.HORIZON)
    assert norm[0] == pytest.approx(np.linalg.norm(paper.X0 - paper.TARGET), rel=1e-9)
    assert np.max(norm[result.t >= 5.0]) <= 1e-3
    assert norm[-1] <= 0.2e-3
    assert np.all(result.theta_J >= paper.BOUNDS.theta_J_min)
    assert np.all(result.theta_J <= paper.BOUNDS.theta_J_max)
    assert np.all(result.theta_K > 0.0)
    summary = summarize(result).to_dict()
    assert summary["settling_time"] is not None and summary["settling_time"] <= 5.0
    assert summary["theta_J_in_bounds"] is True and summary["theta_K_positive"] is True
    assert summary["final_error_norm"] == pytest.approx(norm[-1])
    assert not result.truncated


@pytest.mark.parametrize("case", [1, 2])
def test_paper_case_residual_current_error_is_the_resistance_estimate_mismatch(
    case: int, case_results: dict[int, SimulationResult]
) -> None:
    """The residual current error is the quasi-static resistance-mismatch value.

    At rest, (36) and (5) give Ĩ = (R̂ − R) I_d / (R + K_D): the current error left at
    10 s (about 12 mA on joint 1, above a 1 mA band) is this quasi-static value, i.e. set by
    the slow convergence of R̂ under L_R = 3 (time constant (R + K_D)/(L_R I_d²) ≈ 6 s),
    and it shrinks over the last five seconds.
    """
    result = case_results[case]
    R = paper.ACTUATORS.resistance
    predicted = (result.theta_R[-1] - R) * result.I_d[-1] / (R + paper.GAINS["K_D"])
    np.testing.assert_allclose(result.current_error[-1], predicted, rtol=0.02, atol=2e-5)
    late = np.abs(result.current_error[result.t >= 5.0, 0])
    assert late[-1] < 0.6 * late[0]
    assert np.max(np.abs(result.current_error[-1])) < 0.02


def test_exact_estimates_without_adaptation_converge_and_track_the_current() -> None:
    """Exact estimates without adaptation converge (sanity).

    Sanity: exact estimates, adapt=False: |e(10 s)| < 1 mm and decreasing at the end,
    estimates unchanged, and with exact motor estimates |Ĩ(10 s)| ≤ 1 mA.
    """
    result = _run(paper.controller(None, adapt=False))
    norm = result.error_norm
    assert norm[-1] < 1e-3
    assert norm[-1] < norm[result.t >= 8.0][0] < norm[result.t >= 6.0][0]
    np.testing.assert_array_equal(
        result.theta_J, np.broadcast_to(result.theta_J[0], result.theta_J.shape)
    )
    np.testing.assert_array_equal(
        result.theta_R, np.broadcast_to(paper.ACTUATORS.resistance, result.theta_R.shape)
    )
    assert np.max(np.abs(result.current_error[-1])) <= 1e-3


def test_without_integral_action_gravity_leaves_a_steady_offset() -> None:
    """Without integral action, gravity leaves a steady offset.

    K_I = 0: the error settles to a constant offset well above the 1 mm band (gravity
    is no longer compensated); the same controller without gravity converges, so the
    offset is gravity's; with K_I = 260 (case 1) it is removed.
    """
    no_integral = paper.controller(1, K_I=0.0, allow_zero_integral=True)
    result = _run(no_integral)
    norm = result.error_norm
    assert norm[-1] > 10e-3
    assert abs(norm[-1] - norm[result.t >= 8.0][0]) < 0.01 * norm[-1]
    weightless = ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes="xy", gravity=(0.0, 0.0, 0.0))
    plant = RLEDPlant(weightless, paper.ACTUATORS, paper.DAMPING)
    free = run_closed_loop(plant, no_integral, paper.initial_joints(), paper.HORIZON)
    assert free.error_norm[-1] < 1e-3


def test_sampled_data_controller_at_1khz_regulates_and_matches_continuous_time(
    sampled_case1: SimulationResult, case_results: dict[int, SimulationResult]
) -> None:
    """A 1 kHz digital controller regulates and follows continuous time.

    Sampled-data 1 kHz, case 1: |e(10 s)| ≤ 0.5 mm, and the trajectory stays within a
    few millimetres of the continuous-time one (discretisation effect only).
    """
    sampled = sampled_case1
    continuous = case_results[1]
    assert sampled.error_norm[-1] <= 0.5e-3
    np.testing.assert_allclose(sampled.t, continuous.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(sampled.X - continuous.X)) < 5e-3
    assert np.max(np.abs(sampled.X[-1] - continuous.X[-1])) < 0.05e-3
    assert sampled.record.simulation.mode == "sampled"
    assert sampled.record.simulation.sample_rate == 1000.0


# ------------------------------------------------------------------ integrator checks


def test_continuous_solution_does_not_depend_on_the_integrator() -> None:
    """LSODA at the default tolerances and BDF at tighter ones agree over 1 s."""
    default = _run(paper.controller(1), horizon=1.0)
    tight = _run(paper.controller(1), horizon=1.0, method="BDF", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(default.X, tight.X, rtol=0, atol=1e-6)
    np.testing.assert_allclose(default.I, tight.I, rtol=0, atol=1e-5)


def test_sampled_plant_integration_is_converged_in_substeps() -> None:
    """One RK4 step per 1 ms sample and four give the same sampled-data trajectory."""
    one = _run(paper.controller(1), horizon=1.0, mode="sampled")
    four = _run(paper.controller(1), horizon=1.0, mode="sampled", substeps=4)
    np.testing.assert_allclose(one.X, four.X, rtol=0, atol=1e-8)


def test_sampled_mode_approaches_continuous_time_as_the_rate_grows() -> None:
    """The sampled-data error against continuous time shrinks roughly like the period."""
    reference = _run(paper.controller(1), horizon=0.5, output_rate=100.0)
    gaps = []
    for rate in (500.0, 2000.0):
        sampled = _run(
            paper.controller(1), horizon=0.5, mode="sampled", sample_rate=rate, output_rate=100.0
        )
        gaps.append(float(np.max(np.abs(sampled.X - reference.X))))
    assert gaps[1] < 0.5 * gaps[0]


# -------------------------------------------------------------- noise, limits, output


def test_measurement_noise_is_seeded_and_reproducible() -> None:
    """Same seed → identical runs; another seed → a different run; noise changes u."""
    noise = MeasurementNoise(position_std=1e-4, velocity_std=1e-3, seed=4)
    first = _run(paper.controller(1), horizon=0.3, mode="sampled", noise=noise)
    again = _run(paper.controller(1), horizon=0.3, mode="sampled", noise=noise)
    other = _run(
        paper.controller(1), horizon=0.3, mode="sampled", noise=MeasurementNoise(1e-4, 1e-3, seed=5)
    )
    clean = _run(paper.controller(1), horizon=0.3, mode="sampled")
    np.testing.assert_array_equal(first.u, again.u)
    assert not np.array_equal(first.u, other.u)
    assert not np.array_equal(first.u, clean.u)
    # the recorded error is the TRUE error, not the noisy measurement
    np.testing.assert_allclose(first.e, first.X - paper.TARGET, rtol=0, atol=1e-15)
    assert first.record.simulation.noise == noise


def test_noise_needs_sampled_mode_and_is_validated() -> None:
    """Noise in continuous mode is rejected (a deterministic ODE is needed); bad stds too."""
    with pytest.raises(InvalidParameterError, match="noise.*sampled"):
        _run(paper.controller(1), horizon=0.1, noise=MeasurementNoise(1e-4, 0.0))
    with pytest.raises(InvalidParameterError, match="position_std"):
        MeasurementNoise(position_std=-1.0)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_voltage_limit_is_applied_and_recorded(mode: str) -> None:
    """The actuator voltage limit is applied and recorded.

    With Actuators.voltage_limit, the applied (recorded) voltage never exceeds it and
    the limit is active during the initial transient.
    """
    limited = Actuators(
        inductance=[1.0, 1.0],
        resistance=[15.0, 15.0],
        back_emf=[10.0, 8.0],
        torque_constant=[10.0, 8.0],
        voltage_limit=[100.0, 80.0],
    )
    plant = RLEDPlant(paper.arm(), limited, paper.DAMPING)
    result = run_closed_loop(
        plant, paper.controller(1), paper.initial_joints(), 0.5, SimulationSettings(mode=mode)
    )
    assert np.all(np.abs(result.u) <= np.array([100.0, 80.0]) + 1e-12)
    assert np.isclose(np.max(np.abs(result.u[:, 0])), 100.0)
    assert result.record.actuators == limited


def test_output_grid_follows_output_rate_and_ends_at_the_horizon() -> None:
    """The output grid follows output_rate and ends at the horizon.

    Outputs at k/output_rate up to the horizon (also a non-multiple); sampled mode
    records every sample_rate/output_rate samples.
    """
    continuous = _run(paper.controller(1), horizon=0.2345, output_rate=100.0)
    np.testing.assert_allclose(continuous.t, np.append(np.arange(24) / 100.0, 0.2345))
    sampled = _run(paper.controller(1), horizon=0.2, mode="sampled", output_rate=100.0)
    np.testing.assert_allclose(sampled.t, np.arange(21) / 100.0, atol=1e-12)
    assert sampled.record.simulation.output_rate == 100.0
    assert sampled.record.simulation.recorded_rate == 100.0


def test_progress_bar_only_when_asked_or_slow(capsys: pytest.CaptureFixture[str]) -> None:
    """The progress bar appears only when asked for or on slow runs.

    progress=False prints nothing, progress=True draws a bar on stderr, and the default
    (None) stays silent on a run shorter than the display delay.
    """
    run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), 0.05, progress=False
    )
    assert capsys.readouterr().err == ""
    run_closed_loop(paper.plant(), paper.controller(1), paper.initial_joints(), 0.05, progress=None)
    assert capsys.readouterr().err == ""
    run_closed_loop(paper.plant(), paper.controller(1), paper.initial_joints(), 0.05, progress=True)
    assert "simulating" in capsys.readouterr().err


def test_record_describes_the_arm_the_bounds_and_the_run() -> None:
    """The result's record has what a replay needs; the caller's notes are its metadata."""
    result = run_closed_loop(
        paper.plant(),
        paper.controller(1),
        paper.initial_joints(),
        0.05,
        progress=False,
        metadata={"scenario_yaml": "name: x\n"},
    )
    record = result.record
    assert record.arm.urdf_path == str(PAPER_URDF)
    assert record.arm.tip == "tip" and record.arm.task_axes == "xy"
    assert record.arm.gravity == (0.0, -9.81, 0.0)
    assert record.arm.locked_joints == {} and record.arm.robot_name
    theta_J = record.controller.estimate("theta_J")
    assert theta_J.lower == (0.1, 0.1, -0.5) and theta_J.upper == (1.0, 1.2, 0.5)
    assert record.controller.estimate("theta_K").lower == (1e-3, 1e-3)
    assert record.controller.settings["bounds"]["theta_K_min"] == 1e-3
    assert record.actuators == paper.ACTUATORS
    np.testing.assert_array_equal(record.damping, np.diag(paper.DAMPING))
    np.testing.assert_array_equal(record.q0, paper.initial_joints())
    assert record.qd0 == (0.0, 0.0) and record.I0 == (0.0, 0.0)
    assert record.target == tuple(paper.TARGET) and record.horizon == 0.05
    assert record.simulation == SimulationSettings()  # the defaults: LSODA, rtol 1e-8
    assert record.scenario is None
    assert result.metadata["scenario_yaml"] == "name: x\n"
    assert result.wall_time is not None and result.wall_time > 0.0
    assert result.parameter_names == paper.regressor().names
    assert result.joint_names == ("joint1", "joint2") and result.task_axes == "xy"
    assert [info.name for info in result.estimate_info] == list(result.estimates)


INVALID_RUNS = {
    "mode": ({"mode": "hybrid"}, "invalid mode"),
    "method": ({"method": "Euler"}, "invalid method"),
    "horizon": ({"horizon": 0.0}, "invalid horizon"),
    "horizon-tiny": ({"horizon": 1e-300}, r"invalid horizon = 1e-300: .*at least 1e-06 s"),
    "horizon-inf": ({"horizon": float("inf")}, "invalid horizon"),
    "substeps": ({"mode": "sampled", "substeps": 0}, "invalid substeps"),
    "output_rate": ({"output_rate": -1.0}, "invalid output_rate"),
    "sample_rate": ({"mode": "sampled", "sample_rate": float("nan")}, "invalid sample_rate"),
}


@pytest.mark.parametrize("case", list(INVALID_RUNS), ids=list(INVALID_RUNS))
def test_invalid_run_settings_are_rejected(case: str) -> None:
    """Bad settings raise InvalidParameterError naming the setting."""
    kwargs, message = INVALID_RUNS[case]
    horizon = kwargs.pop("horizon", 0.1)
    with pytest.raises(InvalidParameterError, match=message):
        _run(paper.controller(1), horizon=horizon, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("method", ["LSODA", "BDF", "RK45"])
def test_the_shortest_horizon_runs_to_its_end(method: str) -> None:
    """A run of exactly MIN_HORIZON finishes at once and its record ends at the horizon.

    (LSODA never left t = 0 at a horizon of 1e-300 s: such horizons are refused, the
    shortest accepted one must still run.)
    """
    start = time.perf_counter()
    result = _run(paper.controller(1), horizon=MIN_HORIZON, method=method)
    assert time.perf_counter() - start < 5.0
    assert result.t[0] == 0.0 and result.t[-1] == MIN_HORIZON and not result.truncated
    sampled = _run(paper.controller(1), horizon=MIN_HORIZON, mode="sampled")
    assert sampled.t[-1] == MIN_HORIZON and not sampled.truncated


# ------------------------------------------------------------------------- divergence


def test_digital_current_loop_too_slow_for_its_gain_diverges_with_a_partial_result() -> None:
    """An unstable digital current loop raises with a partial result.

    At 100 Hz, K_D dt / L = 3 > 2: the sampled current loop is unstable. The run raises
    SimulationDivergedError with the time, the state and the record so far (truncated).
    """
    with pytest.raises(SimulationDivergedError) as info:
        _run(paper.controller(1), horizon=5.0, mode="sampled", sample_rate=100.0, output_rate=100.0)
    error = info.value
    assert 0.0 < error.time < 5.0
    assert error.state.shape == (paper.plant().state_size + paper.controller(1).state_size,)
    assert "max_state" in error.reason or "non-finite" in error.reason or "qd" in error.reason
    partial = error.result
    assert isinstance(partial, SimulationResult) and partial.truncated
    assert 0 < partial.t.size and partial.t[-1] <= error.time
    assert partial.divergence is not None
    assert (partial.divergence.time, partial.divergence.reason) == (error.time, error.reason)
    assert summarize(partial).to_dict()["truncated"] is True
    assert isinstance(error, RuntimeError)


def test_continuous_run_stops_at_the_velocity_bound_with_a_partial_result() -> None:
    """The divergence bound on q̇ stops a continuous run with a partial result.

    An absurdly low max_joint_velocity trips the divergence check early in continuous
    mode; the partial record ends before the detection time.
    """
    with pytest.raises(SimulationDivergedError, match="qd") as info:
        _run(paper.controller(1), horizon=2.0, max_joint_velocity=0.05)
    error = info.value
    assert 0.0 < error.time < 2.0
    assert np.max(np.abs(error.state[2:4])) > 0.05
    partial = error.result
    assert partial.truncated and partial.t[-1] <= error.time
    np.testing.assert_allclose(np.diff(partial.t), 1e-3, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(partial.I_d)) and np.all(np.isfinite(partial.u))


class _PoisonedController(SPIDController):
    """The paper controller, but its voltage turns NaN once the tip rises above y = 0.4 m."""

    def step(self, measurement: Measurement, state: np.ndarray) -> SPIDOutput:  # noqa: D102
        out = super().step(measurement, state)
        if measurement.X[1] > 0.4:
            return out._replace(voltage=out.voltage * np.nan)
        return out


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_non_finite_voltage_is_reported_as_divergence(mode: str) -> None:
    """A non-finite voltage is reported as a divergence.

    A NaN voltage (raised from inside the ODE right-hand side in continuous mode) stops the
    run with SimulationDivergedError at the time the tip crossed y = 0.4 m.
    """
    base = paper.controller(1)
    poisoned = _PoisonedController(
        base.regressor, base.target, base.gains, base.initial_estimates, base.bounds
    )
    with pytest.raises(SimulationDivergedError, match="non-finite") as info:
        _run(poisoned, horizon=2.0, mode=mode)
    partial = info.value.result
    assert partial.truncated and 0.05 < info.value.time < 0.5
    assert partial.X[-1, 1] <= 0.405 and np.all(np.isfinite(partial.X))


def test_estimates_stay_inside_tight_bounds_with_a_loose_solver() -> None:
    """Recorded estimates lie inside tight bounds exactly, even with a loose solver.

    The adaptation presses θ̂_J against bounds 2 mm around its start; LSODA at 1e-4 may carry
    the integrator's state past a bound by its tolerance, and the controller uses (and the
    record shows) the projection of that state onto the bounds.
    """
    from rled_control.controllers import SPIDBounds

    start = paper.estimates(1).theta_J
    tight = SPIDBounds(theta_J_min=start - 0.002, theta_J_max=start + 0.002, theta_K_min=1e-3)
    controller = SPIDController(
        paper.regressor(), paper.TARGET, paper.gains(), paper.estimates(1), tight
    )
    result = _run(controller, horizon=2.0, rtol=1e-4, atol=1e-4)
    on_bound = np.isclose(result.theta_J, tight.theta_J_min) | np.isclose(
        result.theta_J, tight.theta_J_max
    )
    assert on_bound.any(), "the projection must be active for this test to mean anything"
    assert np.all(result.theta_J >= tight.theta_J_min)
    assert np.all(result.theta_J <= tight.theta_J_max)
    assert summarize(result).to_dict()["theta_J_in_bounds"] is True


class _IntegralVoltage(Controller):
    """A joint-space test law u = −k_p (q − q_d) − k_d q̇ − ξ with ξ̇ = k_i (q − q_d).

    It keeps one per-joint "estimate" (the integral ξ, positive flag set) and no kinematic
    one: the record, the result, the summary and the figures must follow that description.
    """

    name = "integral_voltage"

    def __init__(self, q_target: np.ndarray, X_target: np.ndarray) -> None:  # noqa: N803
        self._q_target = q_target
        self._X_target = X_target

    @property
    def target(self) -> np.ndarray:  # noqa: D102
        return self._X_target

    @property
    def state_size(self) -> int:  # noqa: D102
        return self._q_target.size

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:  # noqa: D102
        n = self._q_target.size
        return (EstimateInfo("xi", r"\xi", "integral of q - q_d", "V", "joint", n, positive=True),)

    def initial_state(self) -> np.ndarray:  # noqa: D102
        return np.full(self._q_target.size, 0.5)

    def unpack_state(self, state: np.ndarray) -> Any:  # noqa: D102
        return _XiState(state)

    def unpack_state_many(self, states: np.ndarray) -> Any:  # noqa: D102
        return _XiState(np.asarray(states))

    def step(self, measurement: Measurement, state: np.ndarray) -> Any:  # noqa: D102
        error = measurement.q - self._q_target
        voltage = -50.0 * error - 5.0 * measurement.qd - state
        return _XiOutput(voltage, 2.0 * error, np.zeros_like(voltage), measurement.X)


class _XiState(NamedTuple):
    xi: np.ndarray


class _XiOutput(NamedTuple):
    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    error: np.ndarray


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_record_follows_the_estimates_the_controller_describes(mode: str) -> None:
    """A controller's own estimates, and only those, are recorded, summarised and plotted.

    With one per-joint estimate ξ (flagged positive) and no kinematic one: the result has
    exactly ξ, equal to the integral the law defines (trapezoidal check of ξ̇ = 2 (q − q_d)),
    the summary reports ``xi_positive`` and no θ figure, the figures skip the kinematic one.
    """
    from rled_control.commands.run import run_summary
    from rled_control.results.figures import (
        available_figures,
        plot_actuator_estimates,
        plot_kinematic_estimates,
    )

    arm = paper.arm()
    q_target = paper.initial_joints() + np.array([0.2, -0.1])
    controller = _IntegralVoltage(q_target, arm.position(q_target))
    result = run_closed_loop(
        paper.plant(), controller, paper.initial_joints(), 0.3, SimulationSettings(mode=mode)
    )
    assert list(result.estimates) == ["xi"] and result.record.controller.type == "integral_voltage"
    assert result.parameter_names == ()
    # trapezoidal ∫ 2 (q − q_d) dt on the recorded grid
    steps = np.diff(result.t)[:, None] * (result.q[1:] + result.q[:-1] - 2.0 * q_target)
    integral = 0.5 + np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    np.testing.assert_allclose(result.xi, integral, atol=2e-3)
    summary = run_summary(result)
    assert summary["xi_positive"] == bool(np.all(result.xi > 0.0))
    assert summary["xi"] == result.xi[-1].tolist() and summary["estimate_units"] == {"xi": "V"}
    assert not any(key.startswith("theta") for key in summary)
    assert available_figures(result) == [
        "position_errors",
        "currents",
        "actuator_estimates",
        "voltages",
    ]
    with pytest.raises(InvalidParameterError, match="no kinematic estimate"):
        plot_kinematic_estimates(result)
    figure = plot_actuator_estimates(result)
    visible = [axes for axes in figure.axes if axes.get_visible()]
    assert len(visible) == 1 and visible[0].get_ylabel() == r"$\xi$ [V]"
    curves = [line.get_ydata() for line in visible[0].get_lines()]
    for k in range(2):
        assert any(np.array_equal(curve, result.xi[:, k]) for curve in curves)
