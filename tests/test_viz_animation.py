"""Sampling a result into playback frames: real time scale, and the three points shown."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rled_control.errors import InvalidParameterError, UrdfNotFoundError
from rled_control.kinematics import KinematicRegressor
from rled_control.results.result import SimulationResult
from rled_control.viz.animation import (
    arm_from_result,
    believed_kinematics,
    frame_times,
    sample_playback,
)
from tests.arms import load_arm
from tests.browser import synthetic_result

RNG_SEED = 20240605


@settings(max_examples=200, deadline=None)
@given(
    horizon=st.floats(0.0, 100.0),
    fps=st.floats(1.0, 120.0),
    speed=st.floats(0.05, 20.0),
)
def test_frames_span_the_horizon_over_speed(horizon: float, fps: float, speed: float) -> None:
    """Frames start at 0, end exactly at H/s, are 1/f apart except a shorter last one."""
    times = frame_times(horizon, fps, speed)
    assert times[0] == 0.0
    assert times[-1] == horizon / speed
    steps = np.diff(times)
    if steps.size:
        np.testing.assert_allclose(steps[:-1], 1.0 / fps, rtol=1e-9)
        assert 0.0 < steps[-1] <= 1.0 / fps * (1.0 + 1e-9)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_rates_are_rejected(value: float) -> None:
    """A non-positive or non-finite fps or speed is an InvalidParameterError."""
    with pytest.raises(InvalidParameterError):
        frame_times(1.0, value, 1.0)
    with pytest.raises(InvalidParameterError):
        frame_times(1.0, 30.0, value)


@pytest.fixture(scope="module")
def paper_result() -> SimulationResult:
    arm = load_arm("paper")
    return synthetic_result(arm, np.array([0.2, 1.4]), np.array([0.9, 0.6]), horizon=3.0)


@pytest.mark.parametrize("speed", [1.0, 2.5])
def test_frames_interpolate_the_result_and_place_the_three_points(
    paper_result: SimulationResult, speed: float
) -> None:
    """Frames interpolate the result at t0 + s·τ and place the tip, believed tip and target.

    The tip is arm.full_position(q); the believed tip is the regressor's h(q, θ̂_J(t)) on the
    task axes and the true tip's z off them; the target is X_d with the last tip's z.
    """
    arm = load_arm("paper")
    regressor = KinematicRegressor(arm)
    playback = sample_playback(paper_result, arm, regressor, fps=24.0, speed=speed)
    horizon = paper_result.t[-1] - paper_result.t[0]
    assert playback.duration == pytest.approx(horizon / speed, abs=1e-12)
    np.testing.assert_allclose(playback.time, paper_result.t[0] + speed * playback.frame_time)
    for k in range(playback.n_frames):
        t = playback.time[k]
        q = [np.interp(t, paper_result.t, paper_result.q[:, j]) for j in range(arm.n)]
        theta = [np.interp(t, paper_result.t, column) for column in paper_result.theta_J.T]
        np.testing.assert_allclose(playback.q[k], q, atol=1e-12)
        np.testing.assert_allclose(playback.tip[k], arm.full_position(playback.q[k]), atol=1e-12)
        believed = regressor.position(playback.q[k], np.array(theta))
        np.testing.assert_allclose(playback.believed_tip[k, :2], believed, atol=1e-12)
        assert playback.believed_tip[k, 2] == playback.tip[k, 2]
    np.testing.assert_allclose(playback.target[:2], paper_result.X_d)
    assert playback.target[2] == playback.tip[-1, 2]


def test_believed_tip_at_true_parameters_is_the_true_tip() -> None:
    """With θ̂_J equal to the URDF's values, h(q, θ̂_J) (regressor) equals Pinocchio's tip.

    Checked on the UR5 (all three axes) at seeded random configurations.
    """
    arm = load_arm("ur5")
    rng = np.random.default_rng(RNG_SEED)
    q_start, q_end = rng.uniform(-2.0, 2.0, (2, arm.n))
    result = synthetic_result(arm, q_start, q_end, horizon=1.0, samples=11)
    regressor = KinematicRegressor(arm)
    nominal = np.broadcast_to(regressor.theta_nominal, result.theta_J.shape)
    exact = dataclasses.replace(result, estimates={**result.estimates, "theta_J": nominal})
    playback = sample_playback(exact, arm, regressor, fps=10.0)
    np.testing.assert_allclose(playback.believed_tip, playback.tip, atol=1e-9)


def test_wrong_parameter_names_are_rejected(paper_result: SimulationResult) -> None:
    """A result whose θ_J names differ from the believed kinematics' is refused."""
    arm = load_arm("paper")
    record = paper_result.record
    controller = dataclasses.replace(record.controller, parameter_names=("a", "b", "c"))
    renamed = dataclasses.replace(  # same count, other names
        paper_result, record=dataclasses.replace(record, controller=controller)
    )
    with pytest.raises(InvalidParameterError, match="parameter_names"):
        sample_playback(renamed, arm, KinematicRegressor(arm))


def test_arm_is_rebuilt_from_the_record(paper_result: SimulationResult) -> None:
    """The arm rebuilt from a result's record has the same tip map (seeded random q)."""
    arm = load_arm("paper")
    rebuilt = arm_from_result(paper_result)
    assert (rebuilt.tip, rebuilt.task_axes, rebuilt.joint_names) == (
        arm.tip,
        arm.task_axes,
        arm.joint_names,
    )
    np.testing.assert_allclose(rebuilt.gravity, arm.gravity)
    for q in np.random.default_rng(RNG_SEED).uniform(-3.0, 3.0, (5, arm.n)):
        np.testing.assert_allclose(rebuilt.full_position(q), arm.full_position(q), atol=1e-12)
    assert believed_kinematics(paper_result, rebuilt).names == paper_result.parameter_names


def test_missing_urdf_is_reported(paper_result: SimulationResult) -> None:
    """When the URDF the record names is gone, the error names the file."""
    record = paper_result.record
    gone = dataclasses.replace(record.arm, urdf_path="/no/such/folder/arm.urdf")
    moved = dataclasses.replace(paper_result, record=dataclasses.replace(record, arm=gone))
    with pytest.raises(UrdfNotFoundError, match="/no/such/folder/arm.urdf"):
        arm_from_result(moved)


def test_without_a_kinematic_estimate_the_believed_tip_is_the_true_tip(
    paper_result: SimulationResult,
) -> None:
    """A controller without θ̂_J uses the true kinematics: the two tip markers coincide."""
    arm = load_arm("paper")
    record = paper_result.record
    others = tuple(info for info in record.controller.estimates if info.name != "theta_J")
    controller = dataclasses.replace(record.controller, estimates=others, parameter_names=())
    exact = dataclasses.replace(
        paper_result,
        record=dataclasses.replace(record, controller=controller),
        estimates={name: v for name, v in paper_result.estimates.items() if name != "theta_J"},
    )
    assert believed_kinematics(exact, arm) is None
    playback = sample_playback(exact, arm, None, fps=10.0)
    np.testing.assert_array_equal(playback.believed_tip, playback.tip)
    with_estimate = sample_playback(paper_result, arm, KinematicRegressor(arm), fps=10.0)
    assert not np.allclose(with_estimate.believed_tip, with_estimate.tip)
