r"""The believed task-space flow: where the SP-ID law's velocity reference takes the arm.

With a fast velocity loop, the law (9)-(11) makes the joints follow their reference
:math:`\dot q_r = -\alpha\,(\hat J^T(q) s(e) + \nabla\mathcal B(q))` (the transposed-Jacobian
pull of the saturated task error plus, with :mod:`rled_control.controllers.parts.limit_avoidance`,
the joint-limit barrier), :math:`e = \hat h(q, \hat\theta_J) - X_d` on the controller's *believed*
kinematics.
:func:`believed_flow` integrates that reference from a start: a kinematic preview of the
approach that uses only what a controller designer has (the believed kinematics, the limits,
the law's own gains). It tells the default rules of :mod:`rled_control.design.defaults`:

* which configurations the arm passes through and where the approach ends (for a redundant
  arm not where inverse kinematics would put it), so the gains are set for those;
* how long the saturated approach takes, for the predicted settling time and the default
  horizon;
* whether the flow gets stuck before the linear zone (held by a joint limit, or at a point
  where Ĵᵀ s(e) balances the barrier): :func:`rled_control.design.from_arm.start_configuration`
  then prefers another well-conditioned start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

if TYPE_CHECKING:
    from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
    from rled_control.controllers.parts.saturation import SaturationFunction
    from rled_control.kinematics import KinematicRegressor

__all__ = ["FLOW_DURATION", "BelievedFlow", "believed_flow"]

#: Longest stretch of the flow integrated [s].
FLOW_DURATION = 30.0  # [s]
#: Configurations of the flow kept for the gain rule (evenly in time, the end included).
FLOW_SAMPLES = 6


@dataclass(frozen=True)
class BelievedFlow:
    """The believed flow from a start (module docstring).

    Attributes:
        configurations: FLOW_SAMPLES configurations evenly in time, start to end (k, n).
        end: the last configuration (n,): where the flow converged, or where it was after
            the duration.
        approach_time: when every |e_i| fell inside the saturation's linear part, or
            ``None`` if it did not within the duration. [s]
        entered_linear_zone: whether it did.
    """

    configurations: np.ndarray
    end: np.ndarray
    approach_time: float | None
    entered_linear_zone: bool


def believed_flow(
    regressor: KinematicRegressor,
    theta_J: np.ndarray,
    target: np.ndarray,
    start: np.ndarray,
    *,
    alpha: float,
    saturation: SaturationFunction,
    barrier: LimitAvoidance | None,
    lower: np.ndarray,
    upper: np.ndarray,
    duration: float = FLOW_DURATION,
    stop_error: float = 1e-4,
) -> BelievedFlow:
    """Integrate q̇ = −α (Ĵᵀ s(e) + ∇𝓑) from ``start`` until ``stop_error`` (or ``duration``).

    Args:
        regressor: the kinematic regressor (the believed kinematics at ``theta_J``).
        theta_J: θ̂_J (l,).
        target: X_d (m,). [m]
        start: q(0) (n,).
        alpha: α of (10)-(11).
        saturation: s(e); its linear part ends at ``knee × threshold`` for
            :class:`~rled_control.controllers.parts.saturation.LinearSaturation` (half the threshold
            otherwise).
        barrier: the joint-limit barrier, or ``None``.
        lower: joint lower limits (n,), ``-inf`` for none (the flow is kept inside).
        upper: joint upper limits (n,).
        duration: the longest flow time. [s]
        stop_error: the flow stops once every |e_i| is below this. [m]
    """
    theta = np.asarray(theta_J, dtype=float)
    goal = np.asarray(target, dtype=float)
    linear = float(getattr(saturation, "knee", 0.5)) * float(saturation.threshold)
    low = np.where(np.isfinite(lower), lower, -np.inf)
    high = np.where(np.isfinite(upper), upper, np.inf)

    def rate(t: float, q: np.ndarray) -> np.ndarray:
        position = np.clip(q, low, high)
        pull = saturation.s(regressor.position(position, theta) - goal) @ regressor.jacobian(
            position, theta
        )
        if barrier is not None:
            pull = pull + barrier.terms(position).gradient
        return -alpha * pull

    def largest_error(q: np.ndarray) -> float:
        return float(np.max(np.abs(regressor.position(np.clip(q, low, high), theta) - goal)))

    def inside(t: float, q: np.ndarray) -> float:
        return largest_error(q) - linear

    def converged(t: float, q: np.ndarray) -> float:
        return largest_error(q) - stop_error

    inside.direction = -1  # type: ignore[attr-defined]
    converged.terminal = True  # type: ignore[attr-defined]
    converged.direction = -1  # type: ignore[attr-defined]
    start_vector = np.asarray(start, dtype=float)
    solution = solve_ivp(
        rate,
        (0.0, duration),
        start_vector,
        method="RK45",
        rtol=1e-4,
        atol=1e-6,
        events=(inside, converged),
        dense_output=True,
    )
    entered = bool(solution.t_events[0].size) or inside(0.0, start_vector) <= 0.0
    entry = float(solution.t_events[0][0]) if solution.t_events[0].size else 0.0
    end_time = float(solution.t[-1])
    times = np.linspace(0.0, end_time, FLOW_SAMPLES)
    configurations = np.clip(np.asarray(solution.sol(times)).T, low, high)
    return BelievedFlow(
        configurations=configurations,
        end=configurations[-1],
        approach_time=entry if entered else None,
        entered_linear_zone=entered,
    )
