"""The Lyapunov identities with a reference on a believed path (DESIGN.md section 12).

At seeded random closed-loop states (before T*, after T*, feed-forward on and off, and on a
redundant arm with the null-space term), dV₁/dt and dV₂/dt along the closed-loop right-hand
side equal −W plus section 11's named terms plus the path's (analysis.lyapunov_path) to
round-off; each path term is needed (dropped or with its sign flipped the identity fails);
from T* on every path term is exactly 0 and the terms are the path-free law's. The law with a
path is its own step and, for an independent form, the oracle (controllers.spid.reference);
the check computes X_r, Ẋ_r and the offsets of y from the equations itself.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.analysis.along_run import AlongRun, along_run, closed_loop_states
from rled_control.analysis.lyapunov import lyapunov_terms
from rled_control.analysis.lyapunov_path import PATH_TERMS
from rled_control.controllers.parts.reference_path import JointTrajectory, ReferencePath
from rled_control.controllers.spid import SPIDController
from rled_control.controllers.spid.reference import spid_reference
from rled_control.controllers.spid.state import SPIDOutput
from rled_control.design.from_arm import scenario_from_arm
from rled_control.measurement import Measurement
from rled_control.scenario import ResolvedScenario
from rled_control.scenario.loading import load_scenario
from tests.arms import PAPER_URDF

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
T_STAR = 0.6  # [s]
TOLERANCE = 1e-8  # of the state's scale, |W| + Σ|terms|
ALL_PATH = (*PATH_TERMS, "path_current")


@cache
def _paper() -> ResolvedScenario:
    return load_scenario(CONFIGS / "paper_case1.yaml").resolve()


@cache
def _redundant() -> ResolvedScenario:
    """The paper arm regulating x alone (m = 1 < n = 2): the null-space term acts."""
    arm = ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes="x", gravity=(0.0, -9.81, 0.0))
    scenario = scenario_from_arm(arm, [0.5], kinematic_error=0.2, actuator_error=0.3, seed=1)
    return scenario.resolve()


def _controller(
    resolved: ResolvedScenario,
    path: ReferencePath,
    *,
    oracle: bool = False,
    torque_adaptation: str = "paper",
) -> SPIDController:
    """SP-ID with the path: its own step, or (``oracle``) every sample by spid_reference."""
    settings = resolved.controller_settings
    kind = OracleController if oracle else SPIDController
    return kind(
        resolved.regressor,
        resolved.target,
        settings.gains,
        settings.estimates,
        settings.bounds,
        saturation=settings.saturation,
        adapt=settings.adapt,
        limit_avoidance=settings.limit_avoidance,
        torque_adaptation=torque_adaptation,
        reference_path=path,
    )


class OracleController(SPIDController):
    """SP-ID whose step is the oracle, the equations as they read (spid_reference)."""

    def step(self, measurement: Measurement, state: np.ndarray) -> SPIDOutput:
        """(9)-(15) with the path, (36)-(40), by :func:`spid_reference`."""
        out = spid_reference(self, measurement, state)
        return SPIDOutput(*(getattr(out, name) for name in SPIDOutput._fields))


def _tau_index(controller: SPIDController) -> int:
    """Where the clock τ lies in the controller state (right after θ̂_K)."""
    clock = controller.desired_current_law.slices.tau
    assert clock is not None
    return int(clock.start)


def _path(resolved: ResolvedScenario, *, feed_forward: bool, gain: float = 0.0) -> ReferencePath:
    """A C¹ joint path from q0 to a configuration 0.5 rad away, at rest from T* on."""
    q0 = np.asarray(resolved.q0, dtype=float)
    goal = q0 + np.linspace(0.5, -0.3, q0.size)
    middle = 0.5 * (q0 + goal) + 0.05
    trajectory = JointTrajectory(
        np.array([0.0, 0.5 * T_STAR, T_STAR]),
        np.vstack((q0, middle, goal)),
        np.vstack((np.zeros_like(q0), 1.5 * (goal - q0) / T_STAR, np.zeros_like(q0))),
    )
    theta_p = resolved.controller_settings.estimates.theta_J
    return ReferencePath(trajectory, theta_p, feed_forward=feed_forward, null_space_gain=gain)


def _states(
    resolved: ResolvedScenario, controller: SPIDController, taus: list[float], seed: int
) -> np.ndarray:
    """Closed-loop states near the start, every block perturbed, the clock at ``taus``."""
    rng = np.random.default_rng(seed)
    plant = resolved.plant()
    n, sl = plant.n, controller.desired_current_law.slices
    rows = []
    for tau in taus:
        q = np.asarray(resolved.q0) + rng.uniform(-0.4, 0.4, n)
        x_plant = plant.pack_state(q, rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n))
        x_controller = controller.initial_state()
        x_controller[: 2 * n] = rng.uniform(-0.5, 0.5, 2 * n)  # v, z
        x_controller[2 * n :] *= rng.uniform(0.8, 1.2, x_controller.size - 2 * n)
        bounds = controller.bounds
        theta_J = x_controller[sl.theta_J]
        x_controller[sl.theta_J] = np.clip(
            theta_J, bounds.theta_J_min + 1e-3, bounds.theta_J_max - 1e-3
        )
        x_controller[_tau_index(controller)] = tau
        rows.append(np.concatenate((x_plant, x_controller)))
    return np.array(rows)


def _run_at(resolved: ResolvedScenario, controller: SPIDController, states: np.ndarray):
    """dV/dt along the right-hand side at each state (along_run; the times only label)."""
    times = np.arange(len(states), dtype=float)
    return along_run(resolved.plant(), controller, resolved.theta_J_true, times, states)


def _gaps(run: AlongRun, names: tuple[str, ...], function: str) -> np.ndarray:
    """|dV/dt − (−W + Σ terms)| per state over its scale |W| + Σ |terms|."""
    W = run.terms["W1" if function == "V1" else "W2"]
    V_dot = run.V1_dot if function == "V1" else run.V2_dot
    total = sum((run.terms[name] for name in names), np.zeros_like(W))
    scale = np.abs(W) + sum((np.abs(run.terms[name]) for name in names), np.zeros_like(W))
    return np.abs(V_dot + W - total) / scale


def _assert_identities(run: AlongRun) -> None:
    assert run.path
    assert np.max(_gaps(run, run.V1_terms, "V1")) < TOLERANCE
    assert np.max(_gaps(run, run.V2_terms, "V2")) < TOLERANCE


def _assert_each_term_needed(run: AlongRun, names: tuple[str, ...]) -> None:
    """Without the term, or with its sign flipped, the identity fails at some state."""
    for name in names:
        function = "V2" if name == "path_current" else "V1"
        terms = run.V2_terms if function == "V2" else run.V1_terms
        rest = tuple(other for other in terms if other != name)
        assert np.max(_gaps(run, rest, function)) > 1e3 * TOLERANCE, name
        flipped = dataclasses.replace(run, terms={**run.terms, name: -run.terms[name]})
        assert np.max(_gaps(flipped, terms, function)) > 1e3 * TOLERANCE, name


BEFORE = [0.05, 0.13, 0.22, 0.37, 0.41, 0.52]  # [s], away from the knots 0, 0.3, 0.6


@pytest.mark.parametrize(
    ("feed_forward", "oracle", "torque_adaptation"),
    [
        (True, False, "paper"),
        (False, False, "paper"),
        (True, True, "paper"),
        (True, False, "complete"),
    ],
)
def test_identities_before_T_star(feed_forward: bool, oracle: bool, torque_adaptation: str) -> None:
    """Paper arm, before T*: dV/dt = −W + section 11's terms + the path's, to round-off.

    The law's step and the oracle alike; (13c) too (its Δθ_K part of the feed-forward term).
    """
    resolved = _paper()
    path = _path(resolved, feed_forward=feed_forward)
    controller = _controller(resolved, path, oracle=oracle, torque_adaptation=torque_adaptation)
    run = _run_at(resolved, controller, _states(resolved, controller, BEFORE, seed=3))
    _assert_identities(run)
    assert np.all(run.terms["path_null_space"] == 0.0)  # n = m: no null space
    if feed_forward:
        _assert_each_term_needed(run, ("path_reference", "path_cross", "path_feed_forward"))
        _assert_each_term_needed(run, ("path_current",))
    else:
        assert np.all(run.terms["path_feed_forward"] == 0.0)
        _assert_each_term_needed(run, ("path_reference", "path_cross"))


def test_null_space_term_on_a_redundant_arm() -> None:
    """A redundant arm (m = 1 < n = 2), k_N > 0: the null-space term, accounted for."""
    resolved = _redundant()
    path = _path(resolved, feed_forward=True, gain=2.0)
    for oracle in (False, True):
        controller = _controller(resolved, path, oracle=oracle)
        run = _run_at(resolved, controller, _states(resolved, controller, BEFORE, seed=5))
        _assert_identities(run)
        _assert_each_term_needed(run, ALL_PATH)
    controller = _controller(resolved, path, torque_adaptation="complete")
    run = _run_at(resolved, controller, _states(resolved, controller, BEFORE, seed=6))
    _assert_identities(run)
    _assert_each_term_needed(run, ALL_PATH)


def test_after_T_star_the_terms_are_the_paper_laws() -> None:
    """From T* on every path term is exactly 0, and V, W, the terms are the path-free law's."""
    resolved = _redundant()
    controller = _controller(resolved, _path(resolved, feed_forward=True, gain=2.0))
    states = _states(resolved, controller, [T_STAR, T_STAR + 0.01, 3.0, 50.0], seed=7)
    run = _run_at(resolved, controller, states[1:])  # the stencil would straddle T* at T*
    _assert_identities(run)
    for name in ALL_PATH:
        assert np.all(run.terms[name] == 0.0), name
    plain = SPIDController(
        resolved.regressor,
        resolved.target,
        *(getattr(resolved.controller_settings, k) for k in ("gains", "estimates", "bounds")),
        saturation=resolved.controller_settings.saturation,
    )
    plant = resolved.plant()
    for state in states:  # T* itself included: c = 0, q̇_p = 0 there
        with_path = lyapunov_terms(plant, controller, resolved.theta_J_true, state)
        without = np.delete(state, plant.state_size + _tau_index(controller))
        path_free = lyapunov_terms(plant, plain, resolved.theta_J_true, without)
        for name in ALL_PATH:
            assert getattr(with_path, name) == 0.0
        # to round-off (actuator_cross is round-off itself: an absolute floor)
        np.testing.assert_allclose(np.array(with_path), np.array(path_free), rtol=1e-12, atol=1e-9)


def test_along_a_run_with_a_path() -> None:
    """A run through T* (the law's step): the identity along it, the path lines in the report."""
    resolved = _paper()
    controller = _controller(resolved, _path(resolved, feed_forward=True))
    plant = resolved.plant()
    times, states = closed_loop_states(plant, controller, resolved.q0, 0.8, rate=50.0)
    assert np.any(np.isclose(times, 0.3)) and np.any(np.isclose(times, T_STAR))  # knots
    run = along_run(plant, controller, resolved.theta_J_true, times, states)
    assert run.residual(*run.V2_terms) < 1e-9
    assert run.residual(*run.V1_terms, function="V1") < 1e-9
    assert run.size("path_reference") > 1e-4
    assert run.residual(*(t for t in run.V2_terms if t not in ALL_PATH)) > 1e-5
    after = run.times > T_STAR
    for name in ALL_PATH:
        assert np.all(run.terms[name][after] == 0.0)
    text = run.format()
    assert "reference path (DESIGN.md section 12; 0 from T* on)" in text
    assert "path_reference" in text
