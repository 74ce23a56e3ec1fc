"""Inverse kinematics on an arm's model: h(q) = X within the joint limits.

Used to place the arm at a task position X_0 (assumption A9), to tell, before any
simulation, whether a target X_d is within reach (both on the true model), and by the default
gain rules to find where the controller *believes* the target lies (on h(q, θ̂_J)).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

Array = np.ndarray


@dataclass(frozen=True)
class IKSolution:
    """An inverse-kinematics solution.

    Attributes:
        q: joint positions.  # [rad] or [m]
        residual: ‖h(q) − X‖ at ``q``.  # [m]
        converged: whether ``residual`` is below the tolerance and every branch holds.
    """

    q: Array
    residual: float
    converged: bool


def _wrap(arm: ArmModel, q: Array) -> Array:
    """Wrap revolute angles without finite limits to (−π, π]."""
    q = np.array(q, dtype=float)
    for k, kind in enumerate(arm.joint_types):
        limited = np.isfinite(arm.lower_limits[k]) and np.isfinite(arm.upper_limits[k])
        if kind != "prismatic" and not limited:
            q[k] = math.pi - (math.pi - q[k]) % (2.0 * math.pi)
    return q


def inverse_kinematics(
    arm: ArmModel,
    position: Sequence[float] | Array,
    *,
    seed: Sequence[float] | Array | None = None,
    branches: Sequence[tuple[int, int]] = (),
    tolerance: float = 1e-9,
    attempts: int = 48,
    position_function: Callable[[Array], Array] | None = None,
    jacobian_function: Callable[[Array], Array] | None = None,
) -> IKSolution:
    r"""Solve :math:`h(q) = X` on an arm's true kinematics within its joint limits.

    A bounded least-squares problem (:func:`scipy.optimize.least_squares`, trust-region
    reflective, analytic Jacobian) is solved from ``seed`` (if any), the mid-limit
    configuration, then seeded random starts; the first solution that reaches ``tolerance``
    and satisfies every branch constraint is returned.

    Args:
        arm: the (true) arm model.
        position: the task position X (m,).  # [m]
        seed: joint positions to start from first.
        branches: ``(joint index, ±1)`` constraints: ``sign(q[index]) == ±1``.
        tolerance: largest accepted ‖h(q) − X‖.  # [m]
        attempts: number of random starts (a fixed seed makes the result reproducible).
        position_function: h(q) to solve instead of ``arm.position`` (e.g. the believed
            kinematics ``lambda q: regressor.position(q, theta_hat)``); give it together with
            ``jacobian_function``.
        jacobian_function: ∂h/∂q matching ``position_function``.

    Returns:
        The solution, or the closest configuration found with ``converged=False``.
    """
    from scipy.optimize import least_squares

    target = np.asarray(position, dtype=float)
    forward = arm.position if position_function is None else position_function
    derivative = arm.jacobian if jacobian_function is None else jacobian_function
    lower = np.array(arm.lower_limits, dtype=float)
    upper = np.array(arm.upper_limits, dtype=float)
    box_low = np.where(np.isfinite(lower), lower, -math.pi)
    box_high = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(0)
    starts: list[Array] = []
    if seed is not None:
        starts.append(np.asarray(seed, dtype=float))
    starts.append(0.5 * (box_low + box_high))
    starts.extend(rng.uniform(box_low, box_high) for _ in range(attempts))

    def branch_ok(q: Array) -> bool:
        wrapped = _wrap(arm, q)
        return all(sign * wrapped[index] > 0.0 for index, sign in branches)

    best: IKSolution | None = None
    margin = 1e-9 * (box_high - box_low)
    for start in starts:
        x0 = np.clip(
            start,
            np.where(np.isfinite(lower), lower + margin, -np.inf),
            np.where(np.isfinite(upper), upper - margin, np.inf),
        )
        solution = least_squares(
            lambda q: forward(q) - target,
            x0,
            jac=derivative,
            bounds=(lower, upper),
            method="trf",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=200,
        )
        q = _wrap(arm, solution.x)
        residual = float(np.linalg.norm(forward(q) - target))
        converged = residual <= tolerance and branch_ok(q)
        if converged:
            return IKSolution(q=q, residual=residual, converged=True)
        if best is None or residual < best.residual:
            best = IKSolution(q=q, residual=residual, converged=False)
    if best is None:  # pragma: no cover (there is always at least one start)
        raise RuntimeError("inverse_kinematics: no start configuration")
    return best
