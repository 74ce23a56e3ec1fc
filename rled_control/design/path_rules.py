r"""The any-arm builder's path: planned on the believed model, with its gain, horizon and zones.

:func:`rled_control.design.from_arm.scenario_from_arm` plans the moving set-point's joint path
(:func:`~rled_control.design.path_planning.plan_path`) once the start and the gains are fixed,
and writes it as SP-ID's ``reference_path`` section (:func:`reference_path_section`). The
rules that go with it:

**The null-space gain** (:func:`null_space_gain`, n > m only; 0 otherwise). In y the term
enters as :math:`\alpha p_N = \alpha k_N (I - \hat J^{+}\hat J)(q - q_p)`, so once the velocity
loop has converged (y ≈ 0) the self-motion error decays at the rate :math:`\alpha k_N`
[1/s]. The rule sets that rate to the one the gain rules give the slowest task direction at
the goal, :data:`~rled_control.design.loop_gains.OUTER_RATE_RATIO` ×
:data:`~rled_control.design.loop_gains.INTEGRAL_RATE` = 4.5 1/s, and never above the fastest
outer rate :math:`\alpha\bar\sigma^2` the velocity loop was designed for:

.. math::

    k_N = \min(3 r,\ \alpha\bar\sigma^2) / \alpha .

It is arm-generic: a rate, the same for a Panda and a 9-joint generated chain (k_N itself is
in the units of :math:`\hat J^T\hat J`, m²/rad²).

**The horizon** (:func:`~rled_control.design.from_arm.path_horizon`): :math:`T^*` (the
path's end) plus the default horizon (:func:`~rled_control.design.from_arm.default_horizon`,
at least 10 s) of the rules' predicted settling
(:attr:`~rled_control.design.spid_rules.DefaultGains.predicted_settling_time`: the approach,
then the design model's slowest mode down to 1 mm). From :math:`T^*` on the law is the
paper's with :math:`X_r = X_d`, but the arm does not start that regulation at the target:
the path was planned on θ̂_J(0), so at :math:`T^*` the true tip is off by the kinematic
error (a UR5 with ±20 % errors, a 1.8 m move: 7.6 cm at T* = 3.8 s, 1 mm 16 s later). The
regulation's own prediction from the linear zone alone (the rule first tried here) gave that
run 10 s after T* and it ended at 3.6 mm; the rules' whole prediction, whose approach term
covers such an error, is kept.

**Targets inside a barrier zone** (:func:`plan_scenario_path`). The planner's goal must lie
:math:`(1 + \mu)\rho_j` from each limit (:mod:`~rled_control.design.path_planning.limits`).
When it refuses a target with reason ``ik`` and the believed arm reaches it inside the full
joint limits (the zones and margin are in the way, not the reach), the builder narrows the
zones in the way rather than refuse: for each joint whose IK solution :math:`q^\dagger`
(:func:`~rled_control.arm.ik.inverse_kinematics` on the believed kinematics, seeded at q0)
lies at :math:`d_j < (1 + \mu)\rho_j` from a limit,

.. math::

    \rho'_j = \beta\, d_j / (1 + \mu), \qquad \beta = 0.9,

so that :math:`q^\dagger` lies outside the narrowed zone by the margin (β keeps it strictly
inside the goal box), and plans again with the narrowed barrier, which the scenario then
carries (``controller.limit_avoidance.width``). The strength :math:`\mu_j` is kept: the
barrier's pull at the limit, twice the largest saturated task pull on that joint
(:mod:`~rled_control.design.reference_limits`), is what keeps the joint inside its limit, and
it does not depend on :math:`\rho_j`; the cost of a narrower zone is its curvature
:math:`2\mu_j/\rho_j` at the limit (the bound (25) on :math:`\dot p`), which the floor
:math:`\rho'_j \ge` :data:`NARROWEST_ZONE` :math:`\rho_j` keeps within 4× the rule's. A target
that needs a narrower zone than that (a joint within :math:`0.25 \cdot 1.5 / 0.9 \approx
0.42\rho_j` of its limit) is refused as the planner refused it; a target out of the believed
arm's reach is refused as before. Shrinking the margin μ instead was not chosen: it cannot
help a goal inside the zone itself (μ ≥ 0 only moves the box edge between
:math:`\rho_j` and :math:`1.5\rho_j`), and the margin is what keeps the barrier from holding
the real arm, which goes further than the believed one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from rled_control.arm.ik import inverse_kinematics
from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.spid.path_section import KnotsConfig, ReferencePathConfig
from rled_control.design.loop_gains import INTEGRAL_RATE, OUTER_RATE_RATIO
from rled_control.design.path_planning import (
    GOAL_TOLERANCE,
    LIMIT_MARGIN,
    PLANNING_BUDGET,
    PlannedPath,
    plan_path,
)
from rled_control.design.reference_limits import default_limit_avoidance
from rled_control.design.spid_rules import DefaultGains
from rled_control.errors import PathPlanningError
from rled_control.kinematics import KinematicRegressor

__all__ = [
    "NARROWEST_ZONE",
    "NARROWING_SHARE",
    "NULL_SPACE_RATE",
    "ScenarioPath",
    "narrowed_barrier",
    "path_section",
    "null_space_gain",
    "plan_scenario_path",
    "reference_path_section",
    "rule_zones",
]

#: α k_N, the self-motion's rate toward the path: the slowest task direction's rate at the
#: goal by the gain rules (3 r) [1/s].
NULL_SPACE_RATE = OUTER_RATE_RATIO * INTEGRAL_RATE  # [1/s]
#: β: a narrowed zone puts the IK goal this far inside the goal box's edge [-].
NARROWING_SHARE = 0.9
#: A narrowed zone is at least this share of the rule's zone width [-].
NARROWEST_ZONE = 0.25


@dataclasses.dataclass(frozen=True)
class ScenarioPath:
    """The builder's plan and the barrier it was planned with.

    Attributes:
        plan: the planner's result.
        limit_avoidance: the barrier the run uses: the rules', or with some zones narrowed
            (module docstring); ``None`` for an arm without finite limits.
        narrowed: the indices of the joints whose zone was narrowed (``()`` when none).
    """

    plan: PlannedPath
    limit_avoidance: LimitAvoidance | None
    narrowed: tuple[int, ...] = ()


def null_space_gain(arm: ArmModel, gains: DefaultGains) -> float:
    r"""k_N by the module docstring's rule: min(3 r, α σ̄²)/α for n > m, 0 otherwise."""
    if arm.n <= arm.m:
        return 0.0
    alpha = float(gains.gains.alpha)
    return float(min(NULL_SPACE_RATE, alpha * gains.sigma_max**2) / alpha)


def narrowed_barrier(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    barrier: LimitAvoidance,
    margin: float = LIMIT_MARGIN,
) -> tuple[LimitAvoidance, tuple[int, ...]] | None:
    """The barrier with the zones narrowed that a reachable goal needs (module docstring).

    Returns:
        The narrowed barrier and the joints narrowed; ``None`` when the believed arm does not
        reach the target inside the full limits, when no zone is in the way, or when a zone
        would have to be narrower than :data:`NARROWEST_ZONE` of its width.
    """
    solution = inverse_kinematics(
        arm,
        target,
        seed=q0,
        tolerance=GOAL_TOLERANCE,
        attempts=8,
        position_function=lambda q: regressor.position(q, theta),
        jacobian_function=lambda q: regressor.jacobian(q, theta),
    )
    if not solution.converged:
        return None
    q = np.asarray(solution.q, dtype=float)
    width = np.asarray(barrier.width, dtype=float)
    distance = np.minimum(q - barrier.lower, barrier.upper - q)  # inf where unlimited
    inside = np.flatnonzero(distance < (1.0 + margin) * width)
    if inside.size == 0:
        return None
    narrower = width.copy()
    narrower[inside] = NARROWING_SHARE * distance[inside] / (1.0 + margin)
    if np.any(narrower[inside] < NARROWEST_ZONE * width[inside]):
        return None
    return dataclasses.replace(barrier, width=narrower), tuple(int(j) for j in inside)


def plan_scenario_path(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    barrier: LimitAvoidance | None,
    *,
    budget: float = PLANNING_BUDGET,
    seed: int = 0,
    allow_start_collision: bool = False,
    reach_bound: float | None = None,
) -> ScenarioPath:
    """The builder's plan: :func:`plan_path` with the rules' barrier, zones narrowed if needed.

    ``reach_bound``: the planner's (a goal short of X_d by at most this where the believed
    arm's reach is short; the builder gives
    :func:`~rled_control.design.path_planning.goal.kinematic_reach_bound` of its θ̂_J bounds).

    Raises:
        PathPlanningError: the planner's refusal (the first one when narrowing did not help).
        StartInCollisionError: q0 in self-collision and ``allow_start_collision`` off.
    """

    def plan(avoidance: LimitAvoidance | None) -> PlannedPath:
        return plan_path(
            arm,
            regressor,
            theta,
            q0,
            target,
            limit_avoidance=avoidance,
            budget=budget,
            seed=seed,
            allow_start_collision=allow_start_collision,
            reach_bound=reach_bound,
        )

    try:
        return ScenarioPath(plan(barrier), barrier)
    except PathPlanningError as refusal:
        if refusal.reason != "ik" or barrier is None:
            raise
        narrowed = narrowed_barrier(arm, regressor, theta, q0, target, barrier)
        if narrowed is None:
            raise
        try:
            return ScenarioPath(plan(narrowed[0]), narrowed[0], narrowed[1])
        except PathPlanningError:
            raise refusal from None


def reference_path_section(
    plan: PlannedPath, theta_names: Sequence[str], theta: np.ndarray, null_space: float
) -> ReferencePathConfig:
    """SP-ID's ``reference_path`` section for a plan (feed-forward on; the planner's notes).

    θ_J is written by name, with every digit, so the run repeats exactly from the YAML.
    """
    trajectory = plan.trajectory
    return ReferencePathConfig(
        knots=KnotsConfig(
            times=tuple(float(t) for t in trajectory.times),
            positions=tuple(tuple(float(v) for v in row) for row in trajectory.positions),
            velocities=tuple(tuple(float(v) for v in row) for row in trajectory.velocities),
        ),
        theta_J={name: float(value) for name, value in zip(theta_names, theta, strict=True)},
        feed_forward=True,
        null_space_gain=float(null_space),
        kind=plan.kind,  # type: ignore[arg-type]
        planning_time=float(plan.planning_time),
        goal=tuple(float(v) for v in plan.goal),
        goal_residual=float(plan.goal_residual),
    )


def rule_zones(arm: ArmModel) -> LimitAvoidance | None:
    """The rules' barrier zones (their widths depend on the limits only; unit strengths).

    The widths of :func:`~rled_control.design.reference_limits.default_limit_avoidance`,
    which :func:`~rled_control.design.spid_rules.default_gains` gives the run: the plan can
    be made, and refused, before the gains are.
    """
    return default_limit_avoidance(arm, [np.zeros((arm.m, arm.n))], 1.0)


def path_section(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    planned: ScenarioPath,
    gains: DefaultGains,
) -> tuple[LimitAvoidance | None, ReferencePathConfig]:
    """What the builder writes for a plan: the barrier and the section.

    Args:
        arm: the arm.
        regressor: the believed kinematics.
        theta: θ̂_J(0), the drawn estimates the plan was made on.
        planned: :func:`plan_scenario_path` with the :func:`rule_zones`.
        gains: the rules' gains (their barrier's strengths; α and σ̄ for k_N).

    Returns:
        (the run's barrier: the rules', with the plan's narrowed widths; its
        ``reference_path`` section).
    """
    barrier = gains.limit_avoidance
    if barrier is not None and planned.limit_avoidance is not None and planned.narrowed:
        barrier = dataclasses.replace(barrier, width=planned.limit_avoidance.width)
    section = reference_path_section(
        planned.plan, regressor.names, theta, null_space_gain(arm, gains)
    )
    return barrier, section
