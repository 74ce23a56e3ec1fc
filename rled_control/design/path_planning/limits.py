r"""Where the planned path may go, and how fast: the joint box and the rate limits.

**The box.** The run's joint-limit barrier (:func:`rled_control.design.reference_limits.
default_limit_avoidance`, or the barrier the run is given) acts in a zone of width
:math:`\rho_j` inside each finite limit. The goal must lie outside every zone by a margin,
so that the barrier never holds the arm off it:

.. math::

    \underline q_j + (1 + \mu)\rho_j \;\le\; q_{\mathrm{goal},j} \;\le\;
    \bar q_j - (1 + \mu)\rho_j,

with μ the limit margin in zone widths (:data:`LIMIT_MARGIN` = 0.5 by default: the goal is
then :data:`~rled_control.design.reference_limits.FLOW_LIMIT_MARGIN` = 1.5 widths from a
limit, the distance at which the default rules count a believed flow as held by a limit).
The path stays inside the same box, widened only where the start lies deeper: joint j may go
as deep as :math:`q_{0,j}` (a start inside a zone leaves it, it never goes further in). A box
is convex, so the straight line between two of its points stays in it. Joints without finite
limits (continuous, unlimited revolute or prismatic) have no box side.

**The rates** (:func:`default_path_limits`, generic over arms): joint speed
:math:`v_j` = :data:`SPEED_RATIO` × :func:`~rled_control.design.reference_limits.
joint_speeds` (the saturated reference speed, at most the URDF's velocity limit), the speed
reached in :data:`ACCELERATION_TIME` (:math:`a_j = v_j / T_a`) and the acceleration reached in
:data:`JERK_TIME` (:math:`j_j = a_j / T_j`). The path is a reference for a regulator whose
outer loop converges at a few 1/s, not a motion the motors could follow at their rating: the
rule keeps the reference well inside what the default law tracks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.design.reference_limits import FLOW_LIMIT_MARGIN, default_limit_avoidance
from rled_control.errors import InvalidParameterError

__all__ = [
    "ACCELERATION_TIME",
    "JERK_TIME",
    "LIMIT_MARGIN",
    "SPEED_RATIO",
    "JointBox",
    "PathLimits",
    "default_path_limits",
    "joint_box",
]

#: Margin beyond the barrier's zone, in zone widths [-]: 1 + 0.5 = FLOW_LIMIT_MARGIN.
LIMIT_MARGIN = FLOW_LIMIT_MARGIN - 1.0
#: Path speed per unit of the saturated reference speed ``joint_speeds`` [-].
SPEED_RATIO = 0.5
#: Time to reach the path speed from rest at the path acceleration [s].
ACCELERATION_TIME = 0.5  # [s]
#: Time to reach the path acceleration at the path jerk [s].
JERK_TIME = 0.25  # [s]


def _positive(name: str, value: ArrayLike, n: int) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,) or not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise InvalidParameterError(name, array.tolist(), f"give {n} finite values > 0")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class PathLimits:
    """Per-joint rate limits of the time parametrisation.

    Attributes:
        velocity: largest |q̇_j| (n,) [rad/s or m/s].
        acceleration: largest |q̈_j| (n,) [rad/s² or m/s²].
        jerk: largest |dq̈_j/dt| (n,) [rad/s³ or m/s³].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    def __post_init__(self) -> None:
        n = int(np.size(self.velocity))
        for name in ("velocity", "acceleration", "jerk"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), n))

    def to_dict(self) -> dict[str, Any]:
        """Plain lists (for YAML)."""
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "jerk": self.jerk.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PathLimits:
        """The inverse of :meth:`to_dict`."""
        return cls(data["velocity"], data["acceleration"], data["jerk"])


def default_path_limits(arm: ArmModel) -> PathLimits:
    """The rate limits by the module docstring's rule (speed ratio, acceleration and jerk time)."""
    from rled_control.design.reference_limits import joint_speeds

    velocity = SPEED_RATIO * joint_speeds(arm)
    acceleration = velocity / ACCELERATION_TIME
    return PathLimits(velocity, acceleration, acceleration / JERK_TIME)


@dataclass(frozen=True)
class JointBox:
    """The goal's box and the path's box of the module docstring (``±inf`` where unlimited).

    Attributes:
        goal_lower: lowest goal position per joint (n,) [rad or m].
        goal_upper: highest goal position per joint (n,).
        path_lower: lowest path position per joint: ``min(goal_lower, q0)`` (n,).
        path_upper: highest path position per joint: ``max(goal_upper, q0)`` (n,).
        width: the barrier zone widths ρ_j it was built from (n,) [rad or m].
        margin: μ, in zone widths [-].
    """

    goal_lower: np.ndarray
    goal_upper: np.ndarray
    path_lower: np.ndarray
    path_upper: np.ndarray
    width: np.ndarray
    margin: float

    def path_violation(self, q: np.ndarray) -> tuple[int, str] | None:
        """The first joint outside the path box at q, with ``"lower"``/``"upper"``; or ``None``."""
        below = np.flatnonzero(q < self.path_lower)
        above = np.flatnonzero(q > self.path_upper)
        if below.size:
            return int(below[0]), "lower"
        if above.size:
            return int(above[0]), "upper"
        return None


def joint_box(
    arm: ArmModel,
    q0: np.ndarray,
    limit_avoidance: LimitAvoidance | None = None,
    margin: float = LIMIT_MARGIN,
) -> JointBox:
    """The goal and path boxes for a start q0 (module docstring).

    Args:
        arm: the arm (its joint limits).
        q0: the start (n,) [rad or m].
        limit_avoidance: the barrier the run uses; by default the zone widths of
            :func:`~rled_control.design.reference_limits.default_limit_avoidance` (they
            depend on the limits only).
        margin: μ ≥ 0, in zone widths.

    Raises:
        InvalidParameterError: a negative or non-finite margin, or a box with no room (the
            zones and margins of a joint overlap).
    """
    if not (np.isfinite(margin) and margin >= 0.0):
        raise InvalidParameterError("limit_margin", margin, "must be finite and ≥ 0 zone widths")
    lower = np.asarray(arm.lower_limits, dtype=float)
    upper = np.asarray(arm.upper_limits, dtype=float)
    barrier = limit_avoidance
    if barrier is None:
        barrier = default_limit_avoidance(arm, [np.zeros((arm.m, arm.n))], 1.0)
    width = np.zeros(arm.n) if barrier is None else np.asarray(barrier.width, dtype=float)
    reach = (1.0 + margin) * width
    goal_lower = np.where(np.isfinite(lower), lower + reach, -np.inf)
    goal_upper = np.where(np.isfinite(upper), upper - reach, np.inf)
    empty = np.flatnonzero(goal_lower > goal_upper)
    if empty.size:
        j = int(empty[0])
        raise InvalidParameterError(
            "limit_margin",
            margin,
            f"joint '{arm.joint_names[j]}' has no room outside its barrier zones "
            f"(range [{lower[j]:.4g}, {upper[j]:.4g}], zone {width[j]:.4g}): use a smaller margin",
        )
    return JointBox(
        goal_lower=goal_lower,
        goal_upper=goal_upper,
        path_lower=np.minimum(goal_lower, q0),
        path_upper=np.maximum(goal_upper, q0),
        width=width,
        margin=float(margin),
    )
