"""The path planner on the believed model: goal, path, timing, refusals, reproducibility."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from rled_control import ArmModel
from rled_control.arm.collision import SelfCollisionChecker
from rled_control.arm.synthetic import planar_arm_urdf
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.design.flow import believed_flow
from rled_control.design.path_planning import PlannedPath, joint_box, plan_path
from rled_control.design.path_planning.goal import goal_candidates
from rled_control.design.path_planning.timing import interpolant_rates
from rled_control.design.path_planning.validity import RESOLUTION, Validity
from rled_control.design.reference_limits import default_limit_avoidance
from rled_control.errors import PathPlanningError, StartInCollisionError
from rled_control.kinematics import KinematicRegressor

from .arms import load_arm

# UR5 (example-robot-data): a start and a target (the believed tip at the URDF's lengths) for
# which, with seed 0, every goal's straight line collides (found by a seeded search)
UR5_Q0 = np.array([-3.906, 3.343, -1.334, -0.269, -2.874, 2.917])
UR5_TARGET = np.array([0.2034, -0.0734, -0.1262])
# a planar 3-link arm: the law's believed descent from here is held by joint 3's barrier
# about 1 m short of the target; the target needs the elbow flipped
PLANAR_Q0 = np.array([1.032, 0.051, 1.716])
PLANAR_TARGET = np.array([0.1082, -0.7797])


@cache
def planar(tmp: str, collision: bool) -> tuple[ArmModel, KinematicRegressor]:
    path = Path(tmp) / f"planar_{collision}.urdf"
    path.write_text(planar_arm_urdf(collision=collision))
    arm = ArmModel.from_urdf(path, "tip", task_axes="xy")
    return arm, KinematicRegressor(arm)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("planar"))


@pytest.fixture(scope="module")
def ur5() -> tuple[ArmModel, KinematicRegressor]:
    arm = load_arm("ur5")
    return arm, KinematicRegressor(arm)


@pytest.fixture(scope="module")
def ur5_plan(ur5: tuple[ArmModel, KinematicRegressor]) -> PlannedPath:
    arm, regressor = ur5
    return plan_path(arm, regressor, regressor.theta_nominal, UR5_Q0, UR5_TARGET, seed=0)


def dense(plan: PlannedPath, rate: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """Times and the Hermite interpolant at ``rate`` samples per second (not the knots)."""
    times = np.linspace(0.0, plan.end_time, int(plan.end_time * rate) + 2)
    return times, plan.trajectory.evaluate_many(times)[0]


def check_plan(arm: ArmModel, regressor: KinematicRegressor, plan: PlannedPath, q0, target):
    """The properties every plan has (shared by the tests below).

    Starts at q0 and ends at the goal, at rest; h(q_goal, θ̂) = X_d within 1 µm; the goal in
    the box 1.5 barrier widths inside the limits, the path in it (or no deeper than q0); the
    dense interpolant collision-free and within the rate limits (finite differences); every
    knot on the polyline of the waypoints (the joints move in phase along each segment).
    """
    theta = regressor.theta_nominal
    times, q = dense(plan)
    np.testing.assert_array_equal(q[0], q0)
    np.testing.assert_array_equal(plan.trajectory.positions[-1], plan.goal)
    assert np.linalg.norm(regressor.position(plan.goal, theta) - target) <= 1e-6
    assert plan.goal_residual <= 1e-6
    # the box from the barrier's zone widths (1.5 widths from each limit), not the planner's
    width = default_limit_avoidance(arm, [np.zeros((arm.m, arm.n))], 1.0).width
    goal_lower, goal_upper = arm.lower_limits + 1.5 * width, arm.upper_limits - 1.5 * width
    assert np.all(plan.goal >= goal_lower) and np.all(plan.goal <= goal_upper)
    path_lower, path_upper = np.minimum(goal_lower, q0), np.maximum(goal_upper, q0)
    assert np.all(q >= path_lower - 1e-12) and np.all(q <= path_upper + 1e-12)
    step = np.max(np.abs(np.diff(q, axis=0)))
    assert step <= RESOLUTION  # the sample is at least as dense as the planner's own check
    if plan.collision_checked:
        checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
        assert checker.collision_free(q).all()
    velocity = np.diff(q, axis=0) / np.diff(times)[:, None]
    acceleration = np.diff(velocity, axis=0) / np.diff(times)[1:, None]
    assert np.all(np.abs(velocity) <= plan.limits.velocity * (1 + 1e-6))
    assert np.all(np.abs(acceleration) <= plan.limits.acceleration * 1.01)  # FD of a kink
    np.testing.assert_array_equal(plan.trajectory.velocities[[0, -1]], 0.0)
    assert off_polyline(plan.trajectory.positions, plan.waypoints) < 1e-9


def off_polyline(points: np.ndarray, waypoints: np.ndarray) -> float:
    """The largest distance of the points from the polyline through the waypoints."""
    start, end = waypoints[:-1], waypoints[1:]
    span = end - start
    s = np.einsum("psn,sn->ps", points[:, None, :] - start[None], span) / np.einsum(
        "sn,sn->s", span, span
    )
    nearest = start[None] + np.clip(s, 0.0, 1.0)[..., None] * span[None]
    return float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2), axis=1).max())


def test_planned_path_on_ur5_avoids_the_collision_of_the_straight_line(ur5, ur5_plan):
    """UR5 with meshes: the straight line to the goal collides; the planned path does not.

    The plan starts at q0, ends at a goal where h(q, θ̂) = X_d within 1 µm, stays in the box
    and collision-free along its dense interpolant, and within the rate limits.
    """
    arm, regressor = ur5
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    assert ur5_plan.kind == "planned" and ur5_plan.collision_checked
    line = UR5_Q0 + np.linspace(0.0, 1.0, 500)[:, None] * (ur5_plan.goal - UR5_Q0)
    assert not checker.collision_free(line).all()  # the straight line would collide
    assert len(ur5_plan.waypoints) >= 3
    check_plan(arm, regressor, ur5_plan, UR5_Q0, UR5_TARGET)


def test_elbow_flip_past_a_limit_held_descent(folder):
    """A planar 3-link arm whose believed descent is held by a limit gets a path to X_d.

    The law's transposed-Jacobian flow (with the default barrier) ends far from the target
    with joint 3 in its barrier zone; the plan's joint path flips the elbow (q2 changes sign)
    and reaches the goal inside the limits with the margin. Without collision geometry the
    path is the straight line (a box is convex: a straight line between two points in it
    never crosses a limit), and the plan says self-collision was not checked.
    """
    arm, regressor = planar(folder, False)
    theta = regressor.theta_nominal
    barrier = default_limit_avoidance(arm, [regressor.jacobian(PLANAR_Q0, theta)], 0.05)
    flow = believed_flow(
        regressor,
        theta,
        PLANAR_TARGET,
        PLANAR_Q0,
        alpha=5.0,
        saturation=LinearSaturation(0.1),
        barrier=barrier,
        lower=arm.lower_limits,
        upper=arm.upper_limits,
        duration=20.0,
    )
    assert np.linalg.norm(regressor.position(flow.end, theta) - PLANAR_TARGET) > 0.5
    assert flow.end[2] > arm.upper_limits[2] - barrier.width[2]  # held in joint 3's zone
    plan = plan_path(arm, regressor, theta, PLANAR_Q0, PLANAR_TARGET)
    assert plan.kind == "straight" and not plan.collision_checked
    assert np.sign(plan.goal[1]) != np.sign(PLANAR_Q0[1])  # the elbow flipped
    check_plan(arm, regressor, plan, PLANAR_Q0, PLANAR_TARGET)


def test_unreachable_target_is_refused_naming_ik(folder):
    """A target beyond the believed arm's reach: PathPlanningError, reason "ik", with data."""
    arm, regressor = planar(folder, True)
    with pytest.raises(PathPlanningError) as caught:
        plan_path(arm, regressor, regressor.theta_nominal, np.zeros(3), [3.0, 0.0])
    error = caught.value
    assert error.reason == "ik" and isinstance(error, ValueError)
    assert "reach" in error.blocker and error.target == (3.0, 0.0)
    assert "no goal configuration reaches X_d" in str(error)


def test_target_only_inside_the_barrier_zones_names_the_zones(folder):
    """A target reached only with a joint inside its barrier zone: the blocker says so.

    A planar 2-link arm (two IK branches, q2 = ±2.7 here, both in the zone 2.3-2.8 of the
    ±2.8 limits) reaches it; the planner refuses it and names the zones, not the reach.
    """
    path = Path(folder) / "planar2.urdf"
    path.write_text(planar_arm_urdf((0.4, 0.35), collision=False))
    arm = ArmModel.from_urdf(path, "tip", task_axes="xy")
    regressor = KinematicRegressor(arm)
    theta = regressor.theta_nominal
    target = regressor.position(np.array([0.0, 2.7]), theta)  # a tight fold
    with pytest.raises(PathPlanningError) as caught:
        plan_path(arm, regressor, theta, np.zeros(2), target)
    assert caught.value.reason == "ik" and "barrier zones" in caught.value.blocker


def test_start_in_collision_is_refused_unless_allowed(folder):
    """q0 in self-collision: StartInCollisionError naming the pair; allowed, the plan runs."""
    arm, regressor = planar(folder, True)
    theta = regressor.theta_nominal
    q0 = np.array([0.0, 2.5, 2.5])  # link 3 folded onto link 1
    target = regressor.position(np.array([0.3, 0.5, 0.4]), theta)
    with pytest.raises(StartInCollisionError) as caught:
        plan_path(arm, regressor, theta, q0, target)
    assert caught.value.pairs == (("link1", "link3"),)
    assert isinstance(caught.value, PathPlanningError)
    assert "allow_start_collision" in str(caught.value)
    plan = plan_path(arm, regressor, theta, q0, target, allow_start_collision=True)
    assert plan.ignored_pairs == (("link1", "link3"),)
    check_plan_without_pairs(arm, plan)


def check_plan_without_pairs(arm: ArmModel, plan: PlannedPath) -> None:
    """The plan is free of every pair but those the start was allowed to collide with."""
    checker = SelfCollisionChecker(arm, plan.ignored_pairs, ignore_always_colliding=True)
    assert checker.collision_free(dense(plan)[1]).all()


def test_no_path_within_the_budget_names_the_blocker(ur5):
    """A budget too small for the search: reason "no_path", naming the colliding pairs."""
    arm, regressor = ur5
    with pytest.raises(PathPlanningError) as caught:
        plan_path(arm, regressor, regressor.theta_nominal, UR5_Q0, UR5_TARGET, seed=0, budget=1e-5)
    error = caught.value
    assert error.reason == "no_path" and error.pairs
    assert "self-collision of" in error.blocker and "straight line" in error.blocker
    assert all(pair in SelfCollisionChecker(arm).pairs for pair in error.pairs)


def test_same_seed_same_trajectory(ur5, ur5_plan):
    """The same seed gives the identical trajectory (a planned one: OMPL's sampling)."""
    arm, regressor = ur5
    again = plan_path(arm, regressor, regressor.theta_nominal, UR5_Q0, UR5_TARGET, seed=0)
    for name in ("times", "positions", "velocities"):
        np.testing.assert_array_equal(
            getattr(again.trajectory, name), getattr(ur5_plan.trajectory, name)
        )
    np.testing.assert_array_equal(again.waypoints, ur5_plan.waypoints)


def test_yaml_round_trip(ur5_plan):
    """to_dict → YAML → from_dict gives the same plan, to the bit."""
    back = PlannedPath.from_dict(yaml.safe_load(yaml.safe_dump(ur5_plan.to_dict())))
    np.testing.assert_array_equal(back.trajectory.positions, ur5_plan.trajectory.positions)
    np.testing.assert_array_equal(back.waypoints, ur5_plan.waypoints)
    assert back.to_dict() == ur5_plan.to_dict()


def test_interpolant_rates_are_exact(ur5_plan):
    """interpolant_rates equals the largest rates of a very dense sample of the interpolant."""
    speed, acceleration = interpolant_rates(ur5_plan.trajectory)
    times, q = dense(ur5_plan, rate=20000.0)
    velocity = ur5_plan.trajectory.evaluate_many(times)[1]
    np.testing.assert_allclose(np.abs(velocity).max(axis=0), speed, rtol=1e-5, atol=1e-9)
    fd = np.diff(velocity, axis=0) / np.diff(times)[:, None]
    np.testing.assert_allclose(np.abs(fd).max(axis=0), acceleration, rtol=2e-2, atol=1e-6)


def test_continuous_joints_take_the_nearest_equivalent_angle():
    """Kinova (continuous joints): from a start one turn away, the goal is within π of q0.

    On an unlimited revolute joint every q_j + 2πk is the same pose; the goal takes the one
    nearest q0, so the path never turns a joint more than half a turn to get there.
    """
    arm = load_arm("kinova")
    regressor = KinematicRegressor(arm)
    theta = regressor.theta_nominal
    wrap = ~(np.isfinite(arm.lower_limits) & np.isfinite(arm.upper_limits))
    assert wrap.sum() == 3
    middle = np.where(
        wrap, 0.0, 0.5 * (np.nan_to_num(arm.lower_limits) + np.nan_to_num(arm.upper_limits))
    )
    q0 = middle + np.where(wrap, 2.0 * np.pi + 0.3, 0.0)
    target = regressor.position(middle + np.where(wrap, -2.5, 0.4), theta)
    box = joint_box(arm, q0)
    validity = Validity(box, None, arm.joint_names)
    found = goal_candidates(
        arm, regressor, theta, q0, target, box, validity, np.ones(arm.n), 1e-6, seed=0
    )
    assert len(found) > 1  # several branches, each brought to the angle nearest q0
    assert all(np.all(np.abs(goal.q - q0)[wrap] <= np.pi) for goal in found)
    plan = plan_path(arm, regressor, theta, q0, target)
    assert np.all(np.abs(plan.goal - q0)[wrap] <= np.pi)
    check_plan(arm, regressor, plan, q0, target)


def test_reach_bound_takes_the_closest_goal_only_within_the_bound(folder):
    """A target the believed arm falls short of: the closest goal within reach_bound, else ik.

    The planar 3-link arm's reach is 1.05 m (nominal lengths); a target 1.1 m out leaves a
    residual of 5 cm at the stretched configuration. With reach_bound 0.1 m the plan ends
    there (residual recorded, collision-free, inside the box); with 0.01 m, or without a
    bound, it is refused with reason ``ik`` naming the reach.
    """
    arm, regressor = planar(folder, True)
    theta = regressor.theta_nominal
    reach = float(np.sum(theta))
    target = np.array([reach + 0.05, 0.0])
    plan = plan_path(arm, regressor, theta, [0.3, 0.2, 0.1], target, reach_bound=0.1)
    assert plan.goal_residual == pytest.approx(0.05, abs=1e-3)
    assert np.linalg.norm(regressor.position(plan.goal, theta) - target) == pytest.approx(
        plan.goal_residual
    )
    for bound in (0.01, None):
        with pytest.raises(PathPlanningError) as refused:
            plan_path(arm, regressor, theta, [0.3, 0.2, 0.1], target, reach_bound=bound)
        assert refused.value.reason == "ik" and "reach" in refused.value.blocker


def test_a_clearance_is_kept_along_the_plan(folder):
    """plan_path(clearance=d) keeps every checked pair at least d apart, the goal included.

    The planar 3-link arm with collision geometry, to a target whose every goal folds link3
    within 5 cm of link1 (the contact-only plan passes 3.0 cm from it): with d = 3 cm the
    timed path's samples all keep every pair ≥ d apart and the plan records d; with d = 5 cm
    every goal is refused (``goal_collision``, naming the pairs).
    """
    arm, regressor = planar(folder, True)
    theta = regressor.theta_nominal
    q0 = np.array([0.3, 1.2, 1.2])
    target = regressor.position(np.array([0.4, 2.5, 1.4]), theta)
    plain = SelfCollisionChecker(arm, ignore_always_colliding=True)
    model, data = arm.pinocchio_model, plain._data

    def nearest(plan: PlannedPath) -> float:
        samples, _ = plan.trajectory.evaluate_many(np.linspace(0.0, plan.end_time, 300))
        least = np.inf
        for q in samples:
            pin.computeDistances(
                model, data, plain._geometry, plain._geometry_data, arm.to_pinocchio(q)
            )
            least = min(least, *(r.min_distance for r in plain._geometry_data.distanceResults))
        return float(least)

    assert nearest(plan_path(arm, regressor, theta, q0, target)) < 0.05
    kept = plan_path(arm, regressor, theta, q0, target, clearance=0.03)
    assert kept.clearance == 0.03 and nearest(kept) >= 0.03 - 1e-6
    with pytest.raises(PathPlanningError) as refused:
        plan_path(arm, regressor, theta, q0, target, clearance=0.05)
    assert refused.value.reason == "goal_collision" and refused.value.pairs


def test_a_singular_jacobian_on_the_way_is_a_refused_step_not_an_error(tmp_path: Path) -> None:
    """A target near a planar 3-link arm's base, where the IK meets J = 0.

    The tip of q = [0.3, 2.3, 2.0]: the planner answers (a plan or a PathPlanningError), never
    a raw LinAlgError from the damped solve.
    """
    urdf = tmp_path / "planar3.urdf"
    urdf.write_text(planar_arm_urdf())
    arm = ArmModel.from_urdf(urdf, "tip", task_axes="xy")
    regressor = KinematicRegressor(arm)
    target = regressor.position(np.array([0.3, 2.3, 2.0]), regressor.theta_nominal)
    try:
        plan_path(arm, regressor, regressor.theta_nominal, np.array([0.3, 0.5, 0.2]), target)
    except PathPlanningError as refused:
        assert refused.reason
