r"""How hard the joint-velocity reference may pull: the saturation bound and the barrier.

**Saturation.** ``linear_saturation`` with γ such that the saturated reference
:math:`\|\alpha \hat J^T s\|` is at most :data:`NOMINAL_JOINT_SPEED` for every saturated s
(the largest :math:`\|\hat J^T\sigma\|` over sign vectors σ on the configurations
:math:`\mathcal P` of :mod:`~rled_control.design.spid_rules`).
The bound :math:`\bar s` (:func:`saturation_bound`) is also capped per joint: the saturated
:math:`|(\alpha\hat J^T s)_j|` at most :data:`NOMINAL_JOINT_SPEED` (revolute) or
:data:`PRISMATIC_JOINT_SPEED` (prismatic), and the URDF's velocity limit;
:math:`\gamma = 2\bar s/(1 + \kappa)` with the knee κ = :data:`SATURATION_KNEE`.

**Joint limits** (:func:`default_limit_avoidance`): a barrier zone of 10 % of each range (at
most 0.5 rad), whose pull at the limit is twice the largest pull the saturated task term can
exert on that joint.
A believed flow that ends within :data:`FLOW_LIMIT_MARGIN` zone widths of a limit is held there
(:func:`near_limit`).
"""

from __future__ import annotations

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance

__all__ = [
    "BARRIER_STRENGTH_RATIO",
    "BARRIER_WIDTH_MAX",
    "BARRIER_WIDTH_RATIO",
    "FLOW_LIMIT_MARGIN",
    "NOMINAL_JOINT_SPEED",
    "PRISMATIC_BARRIER_WIDTH_RATIO",
    "PRISMATIC_JOINT_SPEED",
    "SATURATION_KNEE",
    "default_limit_avoidance",
    "joint_pull",
    "joint_speeds",
    "near_limit",
    "reference_gain",
    "saturation_bound",
]

#: Norm of the saturated joint-velocity reference α Ĵᵀ s on the path [rad/s].
NOMINAL_JOINT_SPEED = 2.0  # [rad/s]
#: Knee κ of the default ``linear_saturation`` [-].
SATURATION_KNEE = 0.5
#: Barrier zone width per unit of a joint's range [-] ...
BARRIER_WIDTH_RATIO = 0.1
#: ... and at most this [rad] (revolute joints) ...
BARRIER_WIDTH_MAX = 0.5  # [rad]
#: ... and per unit of a prismatic joint's stroke [-].
PRISMATIC_BARRIER_WIDTH_RATIO = 0.25
#: Largest saturated reference speed of a prismatic joint (at most its URDF limit) [m/s].
PRISMATIC_JOINT_SPEED = 0.5  # [m/s]
#: Barrier gradient at a limit per unit of the largest task gradient |(Ĵᵀ s)_j| there [-].
BARRIER_STRENGTH_RATIO = 2.0
#: A believed flow that ends (or whose goal lies) within this many barrier widths of a joint
#: limit counts as held there: the real arm, with its inertia and integrator, goes further
#: than the kinematic flow [-].
FLOW_LIMIT_MARGIN = 1.5


def saturation_bound(arm: ArmModel, jacobians: list[np.ndarray], alpha: float) -> float:
    """s̄ [m]: ‖α Ĵᵀ s‖ ≤ :data:`NOMINAL_JOINT_SPEED` and each joint within :func:`joint_speeds`.

    For every |s_i| ≤ s̄ on the configurations ``jacobians`` (the largest ‖Ĵᵀ σ‖ over sign
    vectors σ, :func:`reference_gain`; the largest Σ_i |Ĵ_ij|, :func:`joint_pull`).
    """
    return min(
        NOMINAL_JOINT_SPEED / (alpha * reference_gain(jacobians, arm.m)),
        float(np.min(joint_speeds(arm) / (alpha * joint_pull(jacobians)))),
    )


def joint_speeds(arm: ArmModel) -> np.ndarray:
    """Each joint's largest saturated reference speed [rad/s or m/s], (n,).

    NOMINAL_JOINT_SPEED (revolute) or PRISMATIC_JOINT_SPEED, at most the URDF's velocity limit.
    """
    nominal = np.array(
        [
            PRISMATIC_JOINT_SPEED if kind == "prismatic" else NOMINAL_JOINT_SPEED
            for kind in arm.joint_types
        ]
    )
    return np.minimum(nominal, np.asarray(arm.velocity_limits, dtype=float))


def joint_pull(jacobians: list[np.ndarray]) -> np.ndarray:
    """The largest Σ_i |Ĵ_ij| over the configurations: |(Ĵᵀ s)_j| / s̄ saturated, (n,)."""
    return np.maximum(
        np.max([np.abs(jacobian).sum(axis=0) for jacobian in jacobians], axis=0), 1e-12
    )


def near_limit(barrier: LimitAvoidance, q: np.ndarray) -> bool:
    """Whether q lies within :data:`FLOW_LIMIT_MARGIN` barrier widths of a joint limit."""
    reach = FLOW_LIMIT_MARGIN * barrier.width
    return bool(np.any(q > barrier.upper - reach) or np.any(q < barrier.lower + reach))


def reference_gain(jacobians: list[np.ndarray], m: int) -> float:
    """Max over the configurations and sign vectors σ of ‖Ĵᵀ σ‖ (‖α Ĵᵀ s‖ / α s̄ saturated)."""
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * m))).reshape(m, -1).T
    return max(float(np.max(np.linalg.norm(signs @ jacobian, axis=1))) for jacobian in jacobians)


def default_limit_avoidance(
    arm: ArmModel, jacobians: list[np.ndarray], saturation_bound: float
) -> LimitAvoidance | None:
    """The joint-limit barrier by the rule of the module docstring (``None``: no limits).

    Zone width ρ_j = :data:`BARRIER_WIDTH_RATIO` of the joint's range, at most
    :data:`BARRIER_WIDTH_MAX`, for a revolute joint, :data:`PRISMATIC_BARRIER_WIDTH_RATIO` for a
    prismatic one (short strokes: the zone is where the joint stops); strength μ_j =
    :data:`BARRIER_STRENGTH_RATIO` × s̄ max Σ_i |Ĵ_ij| on the path: at the limit the barrier's
    pull is twice the largest pull the saturated task term can exert on that joint.
    """
    lower = np.asarray(arm.lower_limits, dtype=float)
    upper = np.asarray(arm.upper_limits, dtype=float)
    span = upper - lower
    limited = np.isfinite(span)
    if not np.any(limited):
        return None
    revolute = np.array([kind != "prismatic" for kind in arm.joint_types])
    ratio = np.where(revolute, BARRIER_WIDTH_RATIO, PRISMATIC_BARRIER_WIDTH_RATIO)
    width = np.where(limited, ratio * np.where(limited, span, 1.0), 1.0)
    width = np.where(revolute & limited, np.minimum(width, BARRIER_WIDTH_MAX), width)
    strength = np.where(
        limited, BARRIER_STRENGTH_RATIO * saturation_bound * joint_pull(jacobians), 0.0
    )
    return LimitAvoidance(lower=lower, upper=upper, width=width, strength=strength)
