"""The Lyapunov identities of SP-ID along closed-loop runs (analysis.lyapunov, issue 22).

Each test integrates a short stretch of a paper scenario and checks, at every recorded
state, dV/dt (the derivative along the closed-loop right-hand side) against −W and the
named terms: with every term the identity holds to round-off; without the term that the
paper's (23) leaves out it does not, while θ̂_K adapts. Independent checks: the central
difference of V along the integrated trajectory, and the İ_d-approximation term against a
difference of I_d itself along the right-hand side.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rled_control.analysis.along_run import along_run, closed_loop_states
from rled_control.analysis.lyapunov import ARGUMENT_COMPLETE, closed_loop_rhs, lyapunov_terms
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.spid import SPIDController
from rled_control.scenario import ResolvedScenario
from rled_control.scenario.loading import load_scenario

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@cache
def _resolved(name: str) -> ResolvedScenario:
    return load_scenario(CONFIGS / name).resolve()


def _controller(resolved: ResolvedScenario, **options: object) -> SPIDController:
    settings = resolved.controller_settings
    changed = dataclasses.replace(settings, **options) if options else settings
    return SPIDController(
        resolved.regressor,
        resolved.target,
        changed.gains,
        changed.estimates,
        changed.bounds,
        saturation=changed.saturation,
        adapt=changed.adapt,
        limit_avoidance=changed.limit_avoidance,
        torque_adaptation=changed.torque_adaptation,
    )


def _check(resolved: ResolvedScenario, controller: SPIDController, horizon: float = 0.6):
    plant = resolved.plant()
    times, states = closed_loop_states(plant, controller, resolved.q0, horizon, rate=100.0)
    return along_run(plant, controller, resolved.theta_J_true, times, states)


def test_paper_law_identity_holds_only_with_the_missing_term() -> None:
    """Paper case 1: dV₂/dt = −W₂ + item 1 + item 3 to round-off; without item 1 it fails."""
    run = _check(_resolved("paper_case1.yaml"), _controller(_resolved("paper_case1.yaml")))
    complete = run.residual(*run.V2_terms)
    assert complete < 1e-9
    without = run.residual("rate_approximation", "stops", "voltage_limit", "actuator_cross")
    assert without > 1e-5 and without > 1e4 * complete
    assert run.size("gain_weight") > 1e-5  # the missing term is there while θ̂_K adapts
    assert run.residual(*run.V1_terms, function="V1") < 1e-9
    assert run.size("actuator_cross") < 1e-12  # (37)-(40) cancel their terms


def test_composite_term_identity() -> None:
    """Γ > 0 (configs/paper_case1_composite.yaml): the same identities, to round-off."""
    resolved = _resolved("paper_case1_composite.yaml")
    controller = _controller(resolved)
    assert controller.desired_current_law.composite
    run = _check(resolved, controller)
    assert run.residual(*run.V2_terms) < 1e-9
    assert run.residual("rate_approximation") > 1e4 * run.residual(*run.V2_terms)


def test_barrier_identity_inside_a_zone() -> None:
    """The barrier active along the run: V₁' with k_p 𝓑 and p in W₁, to round-off."""
    resolved = _resolved("paper_case1.yaml")
    q0 = resolved.q0
    barrier = LimitAvoidance(
        lower=q0 - 1.0, upper=q0 + np.array([0.05, 0.1]), width=[0.3, 0.3], strength=[0.4, 0.4]
    )
    controller = _controller(resolved, limit_avoidance=barrier)
    assert barrier.inside_zone(q0)
    run = _check(resolved, controller, horizon=0.4)
    assert run.residual(*run.V2_terms) < 1e-9
    assert run.residual("rate_approximation") > 1e4 * run.residual(*run.V2_terms)


def test_complete_law_has_no_missing_term() -> None:
    """torque_adaptation="complete" (13c): dV₂/dt = −W₂ + item 3 alone, to round-off."""
    resolved = _resolved("paper_case1.yaml")
    run = _check(resolved, _controller(resolved, torque_adaptation="complete"))
    assert run.complete
    assert run.size("gain_weight") == 0.0
    assert run.residual("rate_approximation") < ARGUMENT_COMPLETE * 1e-3
    assert run.residual(function="V1") > 1e-6  # Ĩ ≠ 0 enters V₁ as yᵀK_NĨ
    assert run.residual("current_coupling", function="V1") < 1e-9


def test_complete_law_on_case_2_with_composite_and_frozen_actuators() -> None:
    """Case 2, (13c) with Γ > 0 and adapt=False: the identity holds with the cross terms."""
    resolved = _resolved("paper_case2.yaml")
    gains = dataclasses.replace(resolved.controller_settings.gains, Gamma=np.array(10.0))
    run = _check(resolved, _controller(resolved, torque_adaptation="complete", gains=gains))
    assert run.residual("rate_approximation") < 1e-9
    frozen = _check(resolved, _controller(resolved, adapt=False), horizon=0.3)
    assert frozen.size("actuator_cross") > 1e-4  # nothing cancels them without (37)-(40)
    assert frozen.size("gain_weight") == 0.0  # θ̂_K frozen: no item-1 term
    assert frozen.residual(*frozen.V2_terms) < 1e-9


def test_derivative_along_the_rhs_is_the_trajectory_derivative() -> None:
    """dV₂/dt at each state is the trajectory's derivative of V₂.

    The central difference of V₂ along the integrated states converges to it as h²
    (halving the sampling interval quarters the gap).
    """
    resolved = _resolved("paper_case1.yaml")
    controller = _controller(resolved)
    plant = resolved.plant()
    gaps = []
    for rate in (2000.0, 4000.0):
        times, states = closed_loop_states(plant, controller, resolved.q0, 0.03, rate=rate)
        window = slice(int(rate * 0.0125), None)
        run = along_run(plant, controller, resolved.theta_J_true, times[window], states[window])
        gaps.append(run.trajectory_agreement)
    assert gaps[1] < 1e-3
    assert 3.5 < gaps[0] / gaps[1] < 4.5


def test_rate_approximation_term_against_a_difference_of_I_d() -> None:
    """Item 3: Ĩᵀ L (İ_d,used − İ_d) with İ_d the derivative of I_d(x) along f(x)."""
    resolved = _resolved("paper_case2.yaml")
    controller = _controller(resolved)
    plant = resolved.plant()
    times, states = closed_loop_states(plant, controller, resolved.q0, 0.2, rate=50.0)
    rhs = closed_loop_rhs(plant, controller)
    split = plant.state_size
    checked = 0
    for x in states[1:]:
        direction = rhs(x)
        h = 1e-6

        def desired(state: np.ndarray) -> np.ndarray:
            return controller.step(plant.measure(state[:split]), state[split:]).desired_current

        rate = (desired(x + h * direction) - desired(x - h * direction)) / (2 * h)
        out = controller.step(plant.measure(x[:split]), x[split:])
        I_tilde = x[2 * plant.n : split] - out.desired_current
        expected = float(I_tilde @ (plant.actuators.inductance * (out.desired_current_rate - rate)))
        term = lyapunov_terms(plant, controller, resolved.theta_J_true, x).rate_approximation
        assert term == pytest.approx(expected, rel=1e-5, abs=1e-9)
        checked += abs(expected) > 1e-6
    assert checked > 0


def test_along_run_refuses_a_non_spid_controller() -> None:
    """V₁, V₂ are SP-ID's: another controller is refused with a clear error."""
    from rled_control.errors import InvalidParameterError
    from rled_control.scenario import scenario_for

    resolved = scenario_for(load_scenario(CONFIGS / "paper_case1.yaml"), "ta_pd").resolve()
    with pytest.raises(InvalidParameterError, match="SP-ID"):
        lyapunov_terms(
            resolved.plant(),
            resolved.controller(),  # type: ignore[arg-type]
            resolved.theta_J_true,
            np.zeros(7),
        )


def test_ta_pd_has_a_rest_away_from_the_goal() -> None:
    """ta_pd's LaSalle set Jᵀ K_p s(e) = 0 holds a singular rest with e ≠ 0 (its docstring)."""
    from scipy.optimize import fsolve

    resolved = _resolved("paper_case1.yaml")
    arm, target = resolved.arm, resolved.target

    def pull(q: np.ndarray) -> np.ndarray:
        return arm.jacobian(q).T @ np.tanh(arm.position(q) - target)

    q = fsolve(pull, [0.83, -0.16], xtol=1e-12)
    np.testing.assert_allclose(pull(q), 0.0, atol=1e-12)
    np.testing.assert_allclose(q, [0.8336, -0.1638], atol=1e-4)
    assert np.linalg.norm(arm.position(q) - target) == pytest.approx(0.302, abs=1e-3)
    assert np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] < 1e-12  # singular


def test_check_along_run_prints_the_residual() -> None:
    """``rled-control check CONFIG --along-run`` prints the residual line (≤ 1e-6)."""
    from tests.test_cli_run import run_cli

    code, stdout, stderr = run_cli(
        "check",
        str(CONFIGS / "paper_case1.yaml"),
        "--samples",
        "8",
        "--along-run",
        "--along-run-horizon",
        "0.3",
    )
    assert code == 0, stderr
    line = next(row for row in stdout.splitlines() if row.startswith("Lyapunov residual"))
    assert float(line.split(":")[1]) <= ARGUMENT_COMPLETE
    assert "residual with the item-1 term" in stdout and "W₂ < 0 on" in stdout


def _rest_state(resolved: ResolvedScenario, controller: SPIDController) -> np.ndarray:
    """The exact rest with true estimates: (q*, 0, I*, v = 0, z*, θ̂ = θ)."""
    from rled_control.arm.ik import inverse_kinematics

    plant = resolved.plant()
    arm, actuators = plant.arm, plant.actuators
    q_star = np.asarray(inverse_kinematics(arm, resolved.target, seed=resolved.q0).q)
    gravity = arm.gravity_torque(q_star)
    K_I = np.broadcast_to(controller.gains.K_I, (plant.n,))
    xc = controller.initial_state().copy()
    blocks = controller.unpack_state(xc)
    blocks.z[:] = -gravity / K_I
    blocks.theta_J[:] = resolved.theta_J_true
    blocks.theta_K[:] = actuators.torque_constant
    blocks.theta_KN_prime[:] = actuators.torque_constant
    blocks.theta_L[:] = actuators.inductance
    blocks.theta_R[:] = actuators.resistance
    blocks.theta_KE[:] = actuators.back_emf
    current = gravity / actuators.torque_constant
    return np.concatenate((plant.pack_state(q_star, np.zeros(plant.n), current), xc))


def test_centred_function_has_its_minimum_at_the_rest() -> None:
    """Item 2: centred at the rest, V₁ is 0 with zero gradient there; the paper's is not."""
    resolved = _resolved("paper_case1.yaml")
    controller = _controller(resolved, torque_adaptation="complete")
    plant = resolved.plant()
    x = _rest_state(resolved, controller)
    q_star = x[: plant.n]
    assert np.linalg.norm(closed_loop_rhs(plant, controller)(x)) < 1e-8  # a rest indeed
    z = plant.state_size + controller.n + np.arange(controller.n)  # the z block

    def values(state: np.ndarray, centred: bool) -> float:
        rest = q_star if centred else None
        return lyapunov_terms(
            plant, controller, resolved.theta_J_true, state, rest_configuration=rest
        ).V1

    assert abs(values(x, True)) < 1e-9
    for index in (*range(plant.n), *z):  # q and z directions
        up, down = x.copy(), x.copy()
        up[index] += 1e-5
        down[index] -= 1e-5
        centred = (values(up, True) - values(down, True)) / 2e-5
        paper = (values(up, False) - values(down, False)) / 2e-5
        assert abs(centred) < 1e-6
        assert abs(paper) > 1e-3  # the paper's V₁ is not stationary at the rest


def test_centred_identity_and_the_paper_law_refused() -> None:
    """Item 2: the centred identity holds to round-off; for the paper's (13) it is refused."""
    from rled_control.errors import InvalidParameterError

    resolved = _resolved("paper_case1.yaml")
    plant = resolved.plant()
    controller = _controller(resolved, torque_adaptation="complete")
    times, states = closed_loop_states(plant, controller, resolved.q0, 0.6, rate=100.0)
    run = along_run(plant, controller, resolved.theta_J_true, times, states, centred_at_rest=True)
    assert run.rest is not None
    assert run.residual("rate_approximation") < 1e-9
    paper = _controller(resolved)
    with pytest.raises(InvalidParameterError, match="complete"):
        along_run(plant, paper, resolved.theta_J_true, times, states, centred_at_rest=True)
