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

**A target the believed arm does not reach** (``reach_bound``). The run's set-point carries
the offset :math:`X_r(\tau) = X_d + h(q_p(\tau), \hat\theta) - h(q_p(T^*), \hat\theta)`
(:mod:`rled_control.controllers.parts.reference_path`), so :math:`X_r(T^*) = X_d` whatever the
goal's residual: the path's goal need not reach X_d on the believed arm, it only has to lead
the arm to where the true one does. When no start reaches the tolerance and the believed arm
does not reach X_d inside the full joint limits either (its reach is short, not the barrier
zones), the goal is the collision-free solution of least residual found in the goal box
(:attr:`GoalCandidate.residual` > tolerance), provided that residual is at most
``reach_bound``. The builder's bound (:func:`kinematic_reach_bound`) is the largest tip
displacement a change of θ inside the adaptation's bounds box can make at any configuration:
:math:`h = Y_h(q)\theta + h_0(q)` with θ the joint-origin translations, so every column of
:math:`Y_h` is a row-restricted column of a rotation, of norm ≤ 1, and

.. math::

    \|h(q, \theta) - h(q, \hat\theta)\| \le \sum_j |\theta_j - \hat\theta_j|
    \le \sum_j \max(\hat\theta_j - \underline\theta_j,\ \overline\theta_j - \hat\theta_j)
    = B .

A target the true arm reaches at some q* in the goal box (with the true θ in the bounds box,
as the bounds are drawn to hold it) is therefore within B of the believed tip at q*: a least
residual above B (up to the IK being a multi-start local search) proves no θ the adaptation
may take reaches X_d there, and the target is refused (``ik``). A target out of the *true*
reach but within B is planned and then refused by the scenario's resolution, which checks
the true reach. Zones in the way (the believed arm reaches X_d inside the full limits) are
refused as before: the builder narrows them (:mod:`rled_control.design.path_rules`).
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
    "kinematic_reach_bound",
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


def kinematic_reach_bound(theta: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    r"""B = Σ_j max(θ̂_j − θ_min_j, θ_max_j − θ̂_j): the module docstring's bound [m].

    Args:
        theta: θ̂_J(0) (l,) [m].
        lower: the adaptation's lower bounds θ_min (l,) [m].
        upper: its upper bounds θ_max (l,) [m].
    """
    estimate = np.asarray(theta, dtype=float)
    spread = np.maximum(estimate - np.asarray(lower, dtype=float), np.asarray(upper) - estimate)
    return float(np.sum(np.maximum(spread, 0.0)))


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
        singular = False
        for _ in range(2):  # the step, then again with the joints it pushes out held
            reduced = matrix * free
            try:
                step = reduced.T @ np.linalg.solve(reduced @ reduced.T + damping**2 * eye, error)
            except np.linalg.LinAlgError:  # J = 0 at a singularity and λ² below round-off
                singular = True
                break
            pushed = ((q <= box.goal_lower) & (step < 0.0)) | ((q >= box.goal_upper) & (step > 0.0))
            if not np.any(pushed & free):
                break
            free &= ~pushed
        if singular:  # refuse the step: a larger λ regularises the next one
            damping *= 4.0
            if damping > IK_DAMPING_MAX:
                break
            continue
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
    reach_bound: float | None = None,
) -> list[GoalCandidate]:
    """The collision-free IK solutions in the goal box, best first (the module's rule).

    ``reach_bound``: the largest residual of a goal accepted when the believed arm's reach is
    short (module docstring); ``None`` refuses every goal beyond the tolerance.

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
    short: list[tuple[float, np.ndarray]] = []  # solutions beyond the tolerance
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
            short.append((residual, q))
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
        closest = _closest(short, validity, regressor, theta, q0, speed, reach_bound)
        if closest:
            return closest
        bound = "" if reach_bound is None else f", beyond the kinematic bound {reach_bound:.3g} m"
        blocker = (
            f"the believed arm's reach: the smallest residual found is {best_residual:.3g} m "
            f"(tolerance {tolerance:.3g} m; inside the full joint limits {full.residual:.3g} m"
            f"{bound})"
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


def _closest(
    short: list[tuple[float, np.ndarray]],
    validity: Validity,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    q0: np.ndarray,
    speed: np.ndarray,
    reach_bound: float | None,
) -> list[GoalCandidate]:
    """The collision-free goal of least residual within ``reach_bound`` (module docstring).

    ``[]`` when there is none (or no bound).
    """
    if reach_bound is None:
        return []
    for residual, q in sorted(short, key=lambda item: item[0]):
        if residual > reach_bound:
            break
        if validity.collides(q):
            continue
        singular = np.linalg.svd(regressor.jacobian(q, theta), compute_uv=False)
        condition = float(singular[-1] / singular[0]) if singular[0] > 0.0 else 0.0
        distance = float(np.linalg.norm((q - q0) / speed))
        return [GoalCandidate(q, residual, condition, distance)]
    return []
