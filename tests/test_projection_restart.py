"""Continuous time: an estimate that reaches its projection bound does not stall the solver.

The projections (14)-(15) put a kink in the right-hand side where an estimate reaches a bound.
The paper's case 1 with θ̂_J redrawn at zero error (the sweeps' zero level: bounds 10 % + 1 cm
around the truth) drives θ̂_J,2 onto its lower bound at about 0.88 s; before the loop moved
the estimate onto the bound and restarted the solver there, LSODA's steps collapsed to
nanoseconds and the run stopped as stalled, on the compiled path or with q(0) moved by a few
ulp on the Python path (which of them met the crawl was round-off).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rled_control.results.summary import summarize
from rled_control.scenario import Scenario, simulate
from rled_control.sweep import ConfigBase, SweepSpec
from rled_control.sweep.plan import plan_sweep
from rled_control.sweep.recipe import scenario_for_run

REPO = Path(__file__).resolve().parent.parent


def zero_error_case1(shift_ulps: int, backend: str) -> Scenario:
    """Case 1 with θ̂_J redrawn at zero error (seed 1), q(0) moved by ``shift_ulps`` ulp.

    Integrated by SciPy (``integrator: scipy``): these tests are of the SciPy loop's restart;
    the kernel's BDF does not crawl here (θ̂_J ends 1e-6 inside its bound, tested at the
    tolerance in tests/test_compiled_integrator.py).
    """
    spec = SweepSpec(
        bases=[ConfigBase(config=str(REPO / "configs" / "paper_case1.yaml"))],
        kinematic_error=[0.0, 0.2],
        seeds=1,
    )
    run = next(r for r in plan_sweep(spec).runs if dict(r.columns)["kinematic_error"] == 0.0)
    scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
    q0 = np.asarray(scenario.resolve().q0, dtype=float)
    for _ in range(abs(shift_ulps)):
        q0 = np.nextafter(q0, np.sign(shift_ulps) * np.inf)
    state = scenario.initial_state.model_copy(update={"q0": tuple(q0.tolist()), "X0": None})
    simulation = scenario.simulation.model_copy(update={"backend": backend, "integrator": "scipy"})
    return scenario.model_copy(update={"initial_state": state, "simulation": simulation})


@pytest.mark.parametrize("backend", ["auto", "python"])
@pytest.mark.parametrize("shift_ulps", [0, 3])
def test_an_estimate_reaching_its_bound_settles_instead_of_stalling(
    backend: str, shift_ulps: int
) -> None:
    """The run reaches 1 mm; θ̂_J stays within its bounds (to 1e-8) and ends on one."""
    scenario = zero_error_case1(shift_ulps, backend)
    result = simulate(scenario)
    assert result.divergence is None
    summary = summarize(result).to_dict()
    assert summary["reached"], summary["reason_detail"]
    bounds = scenario.resolve().controller_settings.bounds
    theta = np.asarray(result.estimates["theta_J"])
    assert np.all(theta >= bounds.theta_J_min - 1e-8) and np.all(theta <= bounds.theta_J_max + 1e-8)
    on_lower = np.isclose(theta[-1], bounds.theta_J_min, rtol=0.0, atol=1e-15)
    assert on_lower.any()


def test_both_paths_agree_through_the_restart() -> None:
    """The compiled and the Python path give the same run through the bound, to 1e-6."""
    compiled = simulate(zero_error_case1(0, "auto"))
    python = simulate(zero_error_case1(0, "python"))
    np.testing.assert_allclose(compiled.q, python.q, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(
        compiled.estimates["theta_J"], python.estimates["theta_J"], rtol=0.0, atol=1e-6
    )


def talos_held_out_run(backend: str) -> Scenario:
    """The generalisation benchmark's run ``--draws-from 200``: talos_arm, given start, 202, 203.

    Built as ``benchmarks/bench_generalization.py`` builds it: target and start the tip of and
    a configuration drawn in the middle half of each joint range (draws 1000 + 202 and
    5000 + 202), ±20 % kinematic and ±30 % actuator error with seed 203, the default rules.
    """
    from rled_control.arm.model import ArmModel
    from rled_control.design.from_arm import scenario_from_arm

    arm = ArmModel.from_example_robot_data(
        "talos_arm", tip="gripper_left_motor_double_link", task_axes="xyz"
    )
    lower, upper = np.asarray(arm.lower_limits), np.asarray(arm.upper_limits)
    quarter = 0.25 * (upper - lower)

    def middle(draw: int) -> np.ndarray:
        return np.random.default_rng(draw).uniform(lower + quarter, upper - quarter)

    scenario = scenario_from_arm(
        arm,
        arm.position(middle(1000 + 202)),
        q0=middle(5000 + 202),
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=203,
        example_robot_data="talos_arm",
    )
    simulation = scenario.simulation.model_copy(update={"backend": backend, "integrator": "scipy"})
    return scenario.model_copy(update={"simulation": simulation})


@pytest.mark.slow
def test_an_estimate_round_off_leaves_inside_its_bound_does_not_fail_the_solver() -> None:
    """The talos_arm run settles: θ̂_J resting on a bound, a few ulp inside, is moved back.

    Before: θ̂_J (arm_left_5_joint.x) rests on its upper bound from 0.4 s; at 2.09 s it sits
    4e-18 m inside with a raw rate of 9e-3 m/s outward, the projected rate jumps there, BDF's
    steps fall from 0.02 s to 1e-14 s and the run ends "ODE solver failed" (the Python path
    the same at 1.64 s). The run keeps the builder's horizon (58.7 s): where the steps fall
    is round-off, and a shorter horizon (t_bound, the crawl threshold) moves it.
    """
    scenario = talos_held_out_run("auto")
    result = simulate(scenario)
    assert result.divergence is None, result.divergence
    summary = result.summary()
    assert summary["reached"], summary["reason_detail"]
    lower = np.array(list(scenario.controller.bounds.theta_J_min.values()))
    upper = np.array(list(scenario.controller.bounds.theta_J_max.values()))
    theta = np.asarray(result.estimates["theta_J"])
    assert np.all(theta >= lower - 1e-8) and np.all(theta <= upper + 1e-8)
    resting = np.isclose(theta, upper, rtol=0.0, atol=1e-15)[:, 2]
    assert resting[(result.t > 0.5) & (result.t < 2.5)].all()  # where the solver failed


def test_an_estimate_just_inside_a_bound_moves_onto_it_only_when_pushed_out() -> None:
    """project_state with a rate: within atol + rtol·|bound| inside and pushed out → on the bound.

    An estimate a few ulp inside its upper bound with an outward rate moves onto the bound, one
    with an inward rate (or with no rate given) stays, one further inside than the band stays,
    and one outside is clipped as before; θ̂_K likewise at its lower bound.
    """
    resolved = zero_error_case1(0, "python").resolve()
    controller = resolved.controller()
    bounds = resolved.controller_settings.bounds
    upper = np.asarray(bounds.theta_J_max, dtype=float)
    lower = np.asarray(bounds.theta_J_min, dtype=float)
    state = np.array(controller.initial_state(), dtype=float)
    blocks = controller.unpack_state(np.arange(state.size, dtype=float))  # each entry's index
    at_J, at_K = int(blocks.theta_J[0]), int(blocks.theta_K[0])
    rate = np.zeros_like(state)
    hair = upper[0] - 5 * np.spacing(upper[0])
    state[at_J] = hair
    rate[at_J] = 9e-3
    state[at_J + 1] = lower[1] + 1e-3  # far inside the band (1e-6 + 1e-6·|bound|)
    rate[at_J + 1] = -9e-3
    state[at_K] = bounds.theta_K_min + 1e-9
    rate[at_K] = -1.0
    band = {"rtol": 1e-6, "atol": 1e-6}
    moved = controller.project_state(state, rate, **band)
    assert moved[at_J] == upper[0]
    assert moved[at_J + 1] == state[at_J + 1]
    assert moved[at_K] == bounds.theta_K_min
    assert controller.project_state(state) is state  # no rate: inside stays as it is
    inward = rate.copy()
    inward[at_J], inward[at_K] = -9e-3, 1.0
    assert controller.project_state(state, inward, **band) is state
    outside = state.copy()
    outside[at_J] = upper[0] + 1e-3
    assert controller.project_state(outside, inward, **band)[at_J] == upper[0]
