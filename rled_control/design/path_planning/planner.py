r"""plan_path: q0 → X_d on the believed model, inside the limits, free of self-collision, timed.

The steps, each in its module:

1. **The box** (:mod:`.limits`): the goal outside every barrier zone by the margin; the path
   in the same box (no deeper than q0 where the start is inside a zone).
2. **The start**: outside the joint limits is refused; in self-collision it is refused
   (:class:`~rled_control.errors.StartInCollisionError`) unless ``allow_start_collision``:
   then the pairs in collision at q0 are left out of every check of this plan (the path may
   keep them in contact or part them) and every other pair is checked as usual; the plan
   records them (:attr:`PlannedPath.ignored_pairs`).
3. **The clearance** (``clearance`` > 0): every check below counts a pair closer than it as
   in collision (coal's ``security_margin``), the goal's included, except the pairs already
   closer than it at q0, which are checked for contact only (a start near a contact is
   planned from, not refused).
4. **The goal** (:mod:`.goal`): IK on :math:`h(q, \hat\theta_J(0))`, several branches, the best
   by the rule there; where the believed arm's reach is short, the closest goal within
   ``reach_bound``.
5. **The joint path** (:mod:`.joint_path`): the straight line where it is valid, else
   RRT-Connect (OMPL) within the budget, simplified.
6. **Time** (:mod:`.timing`): ruckig's rest-to-rest segments, sampled into Hermite knots.
7. **The final check**: the Hermite interpolant itself (not only its knots) is evaluated at a
   step of at most :data:`~.validity.RESOLUTION` in every joint and must stay in the path box
   and free of self-collision; its exact largest rates must be within the limits.

Self-collision is checked with :class:`~rled_control.arm.collision.SelfCollisionChecker`
(``ignore_always_colliding=True``); an arm without usable collision geometry is planned in the
box alone (:attr:`PlannedPath.collision_checked` is ``False``: the path is then always the
straight line, which a convex box always contains).
"""

from __future__ import annotations

import time
from typing import NoReturn

import numpy as np
from numpy.typing import ArrayLike

from rled_control.arm.collision import SelfCollisionChecker
from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.reference_path import JointTrajectory
from rled_control.design.path_planning.goal import goal_candidates
from rled_control.design.path_planning.joint_path import joint_path
from rled_control.design.path_planning.limits import (
    LIMIT_MARGIN,
    PathLimits,
    default_path_limits,
    joint_box,
)
from rled_control.design.path_planning.result import PlannedPath
from rled_control.design.path_planning.timing import interpolant_rates, time_parametrise
from rled_control.design.path_planning.validity import RESOLUTION, Validity
from rled_control.errors import (
    InvalidParameterError,
    PathPlanningError,
    StartInCollisionError,
)
from rled_control.kinematics import KinematicRegressor

__all__ = ["GOAL_TOLERANCE", "PLANNING_BUDGET", "RATE_TOLERANCE", "plan_path"]

#: Largest accepted ‖h(q_goal, θ̂_J(0)) − X_d‖ [m].
GOAL_TOLERANCE = 1e-6  # [m]
#: Wall-time budget of the RRT-Connect search [s].
PLANNING_BUDGET = 1.0  # [s]
#: Relative excess of the interpolant's rates over the limits accepted as rounding [-].
RATE_TOLERANCE = 1e-9


def _vector(name: str, value: ArrayLike, size: int, what: str) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InvalidParameterError(name, np.asarray(value).tolist(), f"give {size} finite {what}")
    return array


def _checker(
    arm: ArmModel,
    q0: np.ndarray,
    target: np.ndarray,
    allow_start_collision: bool,
    clearance: float = 0.0,
) -> tuple[SelfCollisionChecker | None, tuple[tuple[str, str], ...]]:
    """The collision checker of this plan and the start's pairs it leaves out (step 2).

    With a clearance, the pairs closer than it at q0 are checked for contact only (step 3).
    """
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    if not checker.available:
        return None, ()
    pairs = checker.in_collision(q0)
    if pairs and not allow_start_collision:
        raise StartInCollisionError(q0, target, pairs)
    if not pairs and clearance == 0.0:
        return checker, ()
    near: tuple[tuple[str, str], ...] = ()
    if clearance > 0.0:
        near = SelfCollisionChecker(
            arm, pairs, ignore_always_colliding=True, security_margin=clearance
        ).in_collision(q0)
    checker = SelfCollisionChecker(
        arm, pairs, ignore_always_colliding=True, security_margin=clearance, margin_exempt=near
    )
    return checker, pairs


def plan_path(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: ArrayLike,
    q0: ArrayLike,
    target: ArrayLike,
    *,
    limits: PathLimits | None = None,
    limit_avoidance: LimitAvoidance | None = None,
    limit_margin: float = LIMIT_MARGIN,
    budget: float = PLANNING_BUDGET,
    seed: int = 0,
    tolerance: float = GOAL_TOLERANCE,
    allow_start_collision: bool = False,
    reach_bound: float | None = None,
    clearance: float = 0.0,
) -> PlannedPath:
    r"""Plan a timed joint path from q0 to a configuration where the believed tip is at X_d.

    Args:
        arm: the arm (its joint limits, joint types and collision geometry).
        regressor: the believed kinematics :math:`h(q, \theta)` and :math:`\hat J(q, \theta)`.
        theta: θ̂_J(0), the believed lengths the path is planned on (l,) [m].
        q0: the start (n,) [rad or m].
        target: X_d (m,) [m].
        limits: the rate limits; by default :func:`~.limits.default_path_limits`.
        limit_avoidance: the run's joint-limit barrier, whose zones the goal must stay out
            of; by default the zones of
            :func:`~rled_control.design.reference_limits.default_limit_avoidance`.
        limit_margin: μ, the margin beyond the zones, in zone widths (:mod:`.limits`).
        budget: the wall-time budget of the RRT-Connect search, when one is needed [s].
        seed: the seed of the IK starts and of OMPL: the same seed gives the same path.
        tolerance: the largest accepted goal residual ‖h(q_goal, θ̂) − X_d‖ [m].
        allow_start_collision: plan from a start in self-collision (module docstring).
        reach_bound: when the believed arm's reach is short of X_d, the largest goal residual
            accepted (:mod:`.goal`, e.g. :func:`~.goal.kinematic_reach_bound`) [m]; ``None``
            refuses every goal beyond ``tolerance``.
        clearance: the least distance kept between checked link pairs (step 3) [m].

    Returns:
        The plan (:class:`PlannedPath`).

    Raises:
        InvalidParameterError: inputs of the wrong shape, non-finite, or a budget,
            tolerance or margin out of range.
        StartInCollisionError: q0 is in self-collision and ``allow_start_collision`` is off.
        PathPlanningError: the start is outside the joint limits (``"start_outside_limits"``),
            no goal reaches X_d in the box (``"ik"``), every goal collides
            (``"goal_collision"``), no path within the budget (``"no_path"``) or the timed
            path fails its final check (``"trajectory"``); ``blocker`` names what blocked it.
    """
    began = time.perf_counter()
    theta_vector = _vector("theta", theta, regressor.l, "believed lengths [m]")
    start = _vector("q0", q0, arm.n, "joint positions [rad or m]")
    goal_position = _vector("target", target, arm.m, f"task positions '{arm.task_axes}' [m]")
    if not (np.isfinite(budget) and budget > 0.0):
        raise InvalidParameterError("budget", budget, "must be a finite time > 0 [s]")
    if not (np.isfinite(tolerance) and tolerance > 0.0):
        raise InvalidParameterError("tolerance", tolerance, "must be a finite distance > 0 [m]")
    if not (np.isfinite(clearance) and clearance >= 0.0):
        raise InvalidParameterError("clearance", clearance, "must be a finite distance ≥ 0 [m]")
    if reach_bound is not None and not (np.isfinite(reach_bound) and reach_bound >= 0.0):
        raise InvalidParameterError(
            "reach_bound", reach_bound, "must be a finite distance ≥ 0 [m] or None"
        )
    rates = limits if limits is not None else default_path_limits(arm)
    if rates.velocity.size != arm.n:
        raise InvalidParameterError("limits", rates.to_dict(), f"give {arm.n} values per rate")
    outside = np.flatnonzero((start < arm.lower_limits) | (start > arm.upper_limits))
    if outside.size:
        j = int(outside[0])
        raise PathPlanningError(
            "start_outside_limits",
            f"joint '{arm.joint_names[j]}' at {start[j]:.6g}",
            start,
            goal_position,
            valid=f"its limits are [{arm.lower_limits[j]:.6g}, {arm.upper_limits[j]:.6g}]",
        )
    box = joint_box(arm, start, limit_avoidance, limit_margin)
    checker, ignored = _checker(arm, start, goal_position, allow_start_collision, clearance)
    validity = Validity(box, checker, arm.joint_names)
    candidates = goal_candidates(
        arm,
        regressor,
        theta_vector,
        start,
        goal_position,
        box,
        validity,
        rates.velocity,
        tolerance,
        seed,
        reach_bound,
    )
    path = joint_path(start, candidates, validity, budget, seed, straight_only=checker is None)
    if not path.solved or path.goal is None:
        _refuse_no_path(start, goal_position, candidates[0].q, validity, budget, path.seconds)
    trajectory = time_parametrise(path.waypoints, rates)
    _check_trajectory(trajectory, rates, validity, start, goal_position)
    return PlannedPath(
        trajectory=trajectory,
        kind=path.kind,
        goal=path.goal.q,
        goal_residual=path.goal.residual,
        planning_time=time.perf_counter() - began,
        collision_checked=checker is not None,
        waypoints=path.waypoints,
        limits=rates,
        ignored_pairs=ignored,
        clearance=clearance if checker is not None else 0.0,
    )


def _refuse_no_path(
    q0: np.ndarray,
    target: np.ndarray,
    best_goal: np.ndarray,
    validity: Validity,
    budget: float,
    seconds: float,
) -> NoReturn:
    """Raise the ``"no_path"`` refusal, naming the blockers the search met most often."""
    line = validity.segment(q0, best_goal)
    first = validity.first_invalid(line)
    words, pairs = validity.describe_blockers()
    if first is not None:
        at = validity.pairs_at(line[first])
        straight = ", ".join(f"{a}-{b}" for a, b in at) or "the joint box"
        words = (
            f"{words}; the straight line to the best goal first fails at "
            f"{first / (len(line) - 1):.0%} of its length ({straight})"
        )
    raise PathPlanningError(
        "no_path",
        words,
        q0,
        target,
        pairs,
        valid=(
            f"the search ran {seconds:.3g} s of a {budget:.3g} s budget: give a larger budget, "
            "another start or another target"
        ),
    )


def _check_trajectory(
    trajectory: JointTrajectory,
    rates: PathLimits,
    validity: Validity,
    q0: np.ndarray,
    target: np.ndarray,
) -> None:
    """Step 6 of the module docstring: the interpolant, densely, and its exact rates."""
    step = RESOLUTION / float(np.max(rates.velocity))
    count = int(np.ceil(trajectory.end_time / step)) + 1
    times = np.linspace(0.0, trajectory.end_time, count)
    samples, _ = trajectory.evaluate_many(times)
    first = validity.first_invalid(samples)
    if first is not None:
        outside = validity.box.path_violation(samples[first])
        pairs = validity.pairs_at(samples[first])
        what = (
            f"joint '{validity.joint_names[outside[0]]}' past its {outside[1]} box side"
            if outside is not None
            else "self-collision of " + ", ".join(f"{a}-{b}" for a, b in pairs)
        )
        raise PathPlanningError(
            "trajectory",
            f"{what} at τ = {times[first]:.3g} s",
            q0,
            target,
            pairs,
            valid="plan again with another seed",
        )
    speed, acceleration = interpolant_rates(trajectory)
    for name, value, bound in (
        ("velocity", speed, rates.velocity),
        ("acceleration", acceleration, rates.acceleration),
    ):
        over = np.flatnonzero(value > bound * (1.0 + RATE_TOLERANCE))
        if over.size:
            j = int(over[0])
            raise PathPlanningError(
                "trajectory",
                f"the interpolant's {name} {value[j]:.4g} on joint {j} over its limit "
                f"{bound[j]:.4g}",
                q0,
                target,
                valid="give lower rate limits",
            )
