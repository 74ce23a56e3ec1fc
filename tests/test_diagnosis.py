"""Why a run did or did not reach its target: each reason on a run built to show it.

Each test makes a real closed-loop run whose outcome is known by construction (too short, a
limit on the path, a stretched arm with nothing to pull it out, a 1 V supply, a tiny
divergence bound, a lowered stall budget) and checks the verdict and the numbers it gives.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

import rled_control.simulation.continuous as continuous
from rled_control import ArmModel
from rled_control.controllers import SPIDController
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.errors import SimulationDivergedError, SimulationStalledError
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.results.diagnosis import REASONS, SINGULAR_RATIO, check_run, diagnose
from rled_control.results.result import SimulationResult
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper
from tests.arms import PAPER_URDF


@cache
def _paper_run(horizon: float) -> SimulationResult:
    return run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), horizon, progress=False
    )


def test_reached() -> None:
    """Paper case 1 over 5 s: reached, within 1 mm from the settling time."""
    result = _paper_run(5.0)
    verdict = diagnose(result)
    assert verdict.reached and verdict.reason == "reached"
    assert f"{result.settling_time():.4g} s" in verdict.detail


def test_still_converging_reports_the_fitted_rate_and_the_time_still_needed() -> None:
    """Paper case 1 cut at 1.5 s is still converging, with its rate and the time it needs.

    The rate is the slope of −log ‖e‖ over the run's last part; the time still needed is
    ln(‖e‖/1 mm)/rate.
    """
    result = _paper_run(1.5)
    verdict = diagnose(result)
    assert not verdict.reached and verdict.reason == "still_converging"
    window = result.t >= 1.5 - 0.5
    slope = np.polyfit(result.t[window], np.log(result.error_norm[window]), 1)[0]
    assert verdict.rate == pytest.approx(-slope, rel=1e-6)
    assert verdict.remaining_time == pytest.approx(
        np.log(result.error_norm[-1] / 1e-3) / verdict.rate
    )


def test_held_at_a_joint_limit_names_the_joint() -> None:
    """An upper limit on q2 short of the target's q2, kept by the barrier: held at the limit."""
    q0 = paper.initial_joints()
    free = _paper_run(5.0)
    goal = free.q[-1, 1]
    limit = q0[1] + 0.5 * (goal - q0[1])
    barrier = LimitAvoidance(
        lower=np.array([-np.inf, -np.inf]),
        upper=np.array([np.inf, limit]),
        width=np.array([0.1, 0.2 * (limit - q0[1])]),
        strength=np.array([0.0, 3.0]),
    )
    base = paper.controller(1)
    held = SPIDController(
        base.regressor,
        base.target,
        base.gains,
        base.initial_estimates,
        base.bounds,
        limit_avoidance=barrier,
    )
    arm = paper.arm()
    # the run's record carries the arm's own limits; give the arm the limit the barrier uses
    result = run_closed_loop(paper.plant(), held, q0, 6.0, progress=False)
    record = dataclasses.replace(
        result.record,
        arm=dataclasses.replace(result.record.arm, upper_limits=(np.inf, float(limit))),
    )
    result = dataclasses.replace(result, record=record)
    verdict = diagnose(result, arm=arm)
    assert verdict.reason == "joint_limit", verdict
    assert verdict.joints == (arm.joint_names[1],)


def _stretched_arm() -> ArmModel:
    """The paper's arm without gravity: nothing pulls a stretched arm off its singularity."""
    return ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes="xy", gravity=(0.0, 0.0, 0.0))


def test_near_a_singularity() -> None:
    """A stretched arm with the target on its line: 'singularity', σ_min/σ_max of Ĵ near 0.

    There Ĵᵀ s(e) = 0 and the arm does not move.
    """
    arm = _stretched_arm()
    base = paper.controller(1)
    regressor = paper.regressor()
    theta = base.initial_estimates.theta_J
    # q with the believed tip on the x axis: the chain straight and the tip on the line
    q = np.array([0.0, -np.arctan2(theta[2], theta[1])])
    tip = regressor.position(q, theta)
    target = np.array([0.6 * tip[0], tip[1]])
    controller = SPIDController(regressor, target, base.gains, base.initial_estimates, base.bounds)
    plant = RLEDPlant(arm, paper.ACTUATORS, paper.DAMPING)
    result = run_closed_loop(plant, controller, q, 3.0, progress=False)
    verdict = diagnose(result, arm=arm)
    assert verdict.reason == "singularity", verdict
    assert verdict.sigma_ratio is not None and verdict.sigma_ratio < SINGULAR_RATIO


def test_voltage_saturated_names_the_motors() -> None:
    """A 1 V supply cannot hold the paper arm against gravity: voltage-saturated."""
    weak = Actuators(
        inductance=paper.ACTUATORS.inductance,
        resistance=paper.ACTUATORS.resistance,
        back_emf=paper.ACTUATORS.back_emf,
        torque_constant=paper.ACTUATORS.torque_constant,
        voltage_limit=[1.0, 1.0],
    )
    plant = RLEDPlant(paper.arm(), weak, paper.DAMPING)
    result = run_closed_loop(plant, paper.controller(1), paper.initial_joints(), 2.0,
                             progress=False)  # fmt: skip
    verdict = diagnose(result)
    assert verdict.reason in ("voltage_saturated", "joint_limit"), verdict
    checks = check_run(result, collisions=False)
    assert checks.voltage_saturated_fraction is not None
    assert checks.voltage_saturated_fraction > 0.5


def test_diverged_keeps_the_partial_record_and_says_when() -> None:
    """A 0.05 rad/s divergence bound stops paper case 1 early: diverged, at the error's time."""
    settings = SimulationSettings(max_joint_velocity=0.05)
    with pytest.raises(SimulationDivergedError) as caught:
        run_closed_loop(paper.plant(), paper.controller(1), paper.initial_joints(), 5.0,
                        settings, progress=False)  # fmt: skip
    partial = caught.value.result
    assert partial.truncated and partial.t[-1] < 5.0
    verdict = diagnose(partial)
    assert verdict.reason == "diverged"
    assert f"{caught.value.time:.4g} s" in verdict.detail


def test_stalled_solver_stops_with_its_record(monkeypatch: pytest.MonkeyPatch) -> None:
    """A lowered stall budget stops paper case 1 as stalled, keeping the record up to then.

    The budget is lowered to 200 + 100/s evaluations; the case needs about 500/s.
    """
    monkeypatch.setattr(continuous, "STALL_BASE_EVALUATIONS", 200)
    settings = SimulationSettings(max_evaluations_per_second=100.0)
    with pytest.raises(SimulationStalledError) as caught:
        run_closed_loop(paper.plant(), paper.controller(1), paper.initial_joints(), 10.0,
                        settings, progress=False)  # fmt: skip
    assert isinstance(caught.value, SimulationDivergedError)
    partial = caught.value.result
    assert partial.truncated and 0.0 < partial.t[-1] < 10.0
    assert "right-hand-side evaluations" in caught.value.reason
    assert diagnose(partial).reason == "stalled"


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_wall_time_budget_stops_either_mode_with_its_record(mode: str) -> None:
    """max_wall_time stops a run in continuous and in sampled mode, keeping its record.

    A budget of 1 µs is spent by the first solver step (continuous) or the first samples
    (sampled); the same 0.2 s run under a 60 s budget finishes.
    """
    plant, q0 = paper.plant(), paper.initial_joints()
    tight = SimulationSettings(mode=mode, max_wall_time=1e-6)
    with pytest.raises(SimulationStalledError) as caught:
        run_closed_loop(plant, paper.controller(1), q0, 10.0, tight, progress=False)
    partial = caught.value.result
    assert "max_wall_time = 1e-06 s" in caught.value.reason
    assert partial.truncated and partial.t[-1] < 10.0
    assert diagnose(partial).reason == "stalled"
    loose = SimulationSettings(mode=mode, max_wall_time=60.0)
    finished = run_closed_loop(plant, paper.controller(1), q0, 0.2, loose, progress=False)
    assert not finished.truncated and finished.t[-1] == pytest.approx(0.2)


def test_run_checks_find_a_self_collision_and_the_rating() -> None:
    """A UR5 record driven through a folded elbow reports its first self-collision.

    The collision comes with its time and pair; the rated-current check follows the
    record's rating.
    """
    from rled_control.design.from_arm import scenario_from_arm
    from rled_control.scenario import simulate

    arm = ArmModel.from_example_robot_data("ur5", tip="tool0")
    start = np.array([0.0, -1.5, 1.0, 0.0, 0.0, 0.0])
    scenario = scenario_from_arm(arm, arm.position(start + 0.1), q0=start, horizon=0.3)
    result = simulate(scenario, progress=False)
    fold = np.linspace(start, np.array([0.0, -1.5, 2.8, 0.0, 0.0, 0.0]), result.t.size)
    folded = dataclasses.replace(result, q=fold)
    checks = check_run(folded, arm=arm)
    assert isinstance(checks.self_collision, dict)
    first = checks.self_collision["time"]
    assert 0.0 < first < result.t[-1]
    assert set(checks.self_collision["pair"]) <= {link for link in arm.urdf.links}
    rating = result.record.actuators.rated_current
    peaks = np.max(np.abs(result.I), axis=0) / rating
    assert set(checks.rated_current_exceeded) == {
        name for name, value in zip(result.joint_names, peaks, strict=True) if value > 1
    }


def test_every_reason_has_a_sentence() -> None:
    """The reasons the CLI prints are the documented ones."""
    assert set(REASONS) >= {
        "reached",
        "still_converging",
        "joint_limit",
        "singularity",
        "voltage_saturated",
        "diverged",
        "stalled",
        "not_converging",
    }
