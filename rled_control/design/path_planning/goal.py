r"""The goal configuration: IK of :math:`h(q, \hat\theta_J(0)) = X_d` in the goal box, free.

Multi-start bounded Levenberg-Marquardt (:func:`_solve`, the believed Jacobian) on the
*believed* kinematics, bounded by the goal box of :mod:`.limits` (the joint limits less the
barrier zones and the margin). Starts: q0 (clipped into the box) first, then
:data:`GOAL_STARTS` seeded uniform draws in the box (q0 ± π for a joint without limits). A
solution counts when its residual is at most the tolerance; joints without limits are brought
to the angle nearest q0 (q0_j + wrap(q_j − q0_j) in (−π, π]); solutions within
:data:`SAME_GOAL` of one found before are the same branch.

**The rule** (:func:`goal_candidates`): of the solutions free of self-collision, the
well-conditioned ones (:math:`\sigma_{\min}/\sigma_{\max}(\hat J) \ge` :data:`CONDITION_MIN`)
come first, each group sorted by its distance from q0 in time at the path speed,
:math:`\|(q - q_0) / v\|_2` (:class:`~.limits.PathLimits`): the nearest well-conditioned
branch is the best, an ill-conditioned one is used only when no other exists.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rled_control.arm.ik import inverse_kinematics
from rled_control.arm.model import ArmModel
from rled_control.design.path_planning.limits import JointBox
from rled_control.design.path_planning.validity import Validity
from rled_control.errors import PathPlanningError
from rled_control.kinematics import KinematicRegressor

__all__ = [
    "CONDITION_MIN",
    "GOAL_STARTS",
    "IK_DAMPING",
    "IK_DAMPING_MAX",
    "IK_DAMPING_MIN",
    "IK_ITERATIONS",
    "SAME_GOAL",
    "GoalCandidate",
    "goal_candidates",
    "unlimited_revolute",
]

#: Levenberg-Marquardt steps per start at most.
IK_ITERATIONS = 200
#: Initial, least and largest damping λ of a step [m] (λ beyond the largest: a local minimum).
IK_DAMPING = 1e-2
IK_DAMPING_MIN = 1e-9
IK_DAMPING_MAX = 1e3
#: Seeded random IK starts after q0.
GOAL_STARTS = 12
#: Two solutions closer than this in every joint are one branch [rad or m].
SAME_GOAL = 1e-3
#: σ_min/σ_max(Ĵ) at or above this is well-conditioned [-] (κ ≤ 20: the weakest task direction
#: converges at most 400× slower than the strongest, the κ² spread of the research note).
CONDITION_MIN = 0.05


@dataclass(frozen=True)
class GoalCandidate:
    """One IK solution.

    Attributes:
        q: the configuration (n,) [rad or m].
        residual: ‖h(q, θ̂) − X_d‖ [m].
        condition: σ_min/σ_max of Ĵ(q, θ̂) [-].
        distance: ‖(q − q0)/v‖₂, in seconds at the path speed [s].
    """

    q: np.ndarray
    residual: float
    condition: float
    distance: float


def unlimited_revolute(arm: ArmModel) -> np.ndarray:
    """Which joints are revolute without finite limits (continuous ones included), (n,)."""
    limited = np.isfinite(arm.lower_limits) & np.isfinite(arm.upper_limits)
    return np.array([kind != "prismatic" for kind in arm.joint_types]) & ~limited


def _nearest_angle(q: np.ndarray, q0: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    turned = q0 + np.mod(q - q0 + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrap, turned, q)


def _solve(
    position: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    target: np.ndarray,
    start: np.ndarray,
    box: JointBox,
    tolerance: float,
) -> np.ndarray:
    r"""Levenberg-Marquardt in the goal box from ``start``; the last iterate.

    Step :math:`\Delta q = J_F^T (J_F J_F^T + \lambda^2 I)^{-1} e` over the free joints F (a
    joint at a box side whose step would leave the box is held there), accepted when it
    lowers ‖e‖ (then λ halves) and refused otherwise (λ grows four-fold); at most
    :data:`IK_ITERATIONS` steps, or until ‖e‖ ≤ tolerance / 10.
    """
    q = np.clip(start, box.goal_lower, box.goal_upper)
    error = target - position(q)
    norm = float(np.linalg.norm(error))
    damping = IK_DAMPING
    eye = np.eye(target.size)
    for _ in range(IK_ITERATIONS):
        if norm <= 0.1 * tolerance:
            break
        matrix = jacobian(q)
        free = np.ones(q.size, dtype=bool)
        for _ in range(2):  # the step, then again with the joints it pushes out held
            reduced = matrix * free
            step = reduced.T @ np.linalg.solve(reduced @ reduced.T + damping**2 * eye, error)
            pushed = ((q <= box.goal_lower) & (step < 0.0)) | ((q >= box.goal_upper) & (step > 0.0))
            if not np.any(pushed & free):
                break
            free &= ~pushed
        trial = np.clip(q + step, box.goal_lower, box.goal_upper)
        trial_error = target - position(trial)
        trial_norm = float(np.linalg.norm(trial_error))
        if trial_norm < norm:
            q, error, norm = trial, trial_error, trial_norm
            damping = max(0.5 * damping, IK_DAMPING_MIN)
        else:
            damping *= 4.0
            if damping > IK_DAMPING_MAX:
                break
    return q


def goal_candidates(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    box: JointBox,
    validity: Validity,
    speed: np.ndarray,
    tolerance: float,
    seed: int,
) -> list[GoalCandidate]:
    """The collision-free IK solutions in the goal box, best first (the module's rule).

    Raises:
        PathPlanningError: ``reason="ik"`` when no start reaches the tolerance in the goal box
            (the blocker says whether the believed arm reaches X_d inside the full joint
            limits, i.e. only the barrier zones and margin are in the way);
            ``reason="goal_collision"`` when every solution is in self-collision.
    """
    wrap = unlimited_revolute(arm)
    low = np.where(np.isfinite(box.goal_lower), box.goal_lower, q0 - np.pi)
    high = np.where(np.isfinite(box.goal_upper), box.goal_upper, q0 + np.pi)
    rng = np.random.default_rng(seed)
    starts = [np.clip(q0, low, high)] + [rng.uniform(low, high) for _ in range(GOAL_STARTS)]
    solutions: list[GoalCandidate] = []
    colliding: list[tuple[np.ndarray, tuple[tuple[str, str], ...]]] = []
    best_residual, best_q = np.inf, q0
    for start in starts:
        solved = _solve(
            lambda q: regressor.position(q, theta),
            lambda q: regressor.jacobian(q, theta),
            target,
            start,
            box,
            tolerance,
        )
        q = _nearest_angle(solved, q0, wrap)
        residual = float(np.linalg.norm(regressor.position(q, theta) - target))
        if residual < best_residual:
            best_residual, best_q = residual, q
        if residual > tolerance:
            continue
        known = [c.q for c in solutions] + [c[0] for c in colliding]
        if any(np.max(np.abs(q - other)) < SAME_GOAL for other in known):
            continue
        if validity.collides(q):
            colliding.append((q, validity.pairs_at(q)))
            continue
        singular = np.linalg.svd(regressor.jacobian(q, theta), compute_uv=False)
        condition = float(singular[-1] / singular[0]) if singular[0] > 0.0 else 0.0
        distance = float(np.linalg.norm((q - q0) / speed))
        solutions.append(GoalCandidate(q, residual, condition, distance))
    if solutions:
        return sorted(solutions, key=lambda c: (c.condition < CONDITION_MIN, c.distance))
    if colliding:
        counts: dict[tuple[str, str], int] = {}
        for _, pairs in colliding:
            for pair in pairs:
                counts[pair] = counts.get(pair, 0) + 1
        ranked = sorted(counts, key=lambda pair: -counts[pair])
        listed = ", ".join(f"{a}-{b}" for a, b in ranked[:4])
        raise PathPlanningError(
            "goal_collision",
            f"self-collision of {listed} at all {len(colliding)} goal configurations found",
            q0,
            target,
            ranked,
            valid="choose a target the arm reaches without folding onto itself",
        )
    full = inverse_kinematics(
        arm,
        target,
        seed=q0,
        tolerance=tolerance,
        attempts=8,
        position_function=lambda q: regressor.position(q, theta),
        jacobian_function=lambda q: regressor.jacobian(q, theta),
    )
    if full.converged:
        outside = [
            arm.joint_names[j]
            for j in range(arm.n)
            if not box.goal_lower[j] <= full.q[j] <= box.goal_upper[j]
        ]
        blocker = (
            "the joint-limit barrier zones and margin: the believed arm reaches X_d only with "
            f"{', '.join(outside)} within {1.0 + box.margin:g} zone widths of a limit"
        )
    else:
        blocker = (
            f"the believed arm's reach: the smallest residual found is {best_residual:.3g} m "
            f"(tolerance {tolerance:.3g} m; inside the full joint limits {full.residual:.3g} m)"
        )
    raise PathPlanningError(
        "ik",
        blocker,
        q0,
        target,
        valid=(
            "choose a target the believed arm h(q, θ̂_J(0)) reaches with every limited joint "
            f"at least {1.0 + box.margin:g} barrier-zone widths inside its limits, or a smaller "
            f"limit_margin (closest configuration found: {np.round(best_q, 3).tolist()})"
        ),
    )
