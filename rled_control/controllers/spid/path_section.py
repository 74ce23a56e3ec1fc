r"""SP-ID's ``reference_path`` section: the moving set-point on a believed path (an extension).

Absent (the default) is the paper's law, X_d constant. Given, step 1 regulates to the moving
set-point X_r(τ) of :mod:`rled_control.controllers.parts.reference_path` (the equations are
there):

.. code-block:: yaml

    controller:
      type: spid
      ...
      reference_path:
        knots:                  # q_p(τ): a cubic Hermite spline through (t_k, q_k, q̇_k)
          times: [0.0, 0.5, 1.0]                    # [s], from 0, increasing; T* the last
          positions: [[0.1, 0.2], [0.3, 0.5], [0.5, 0.8]]   # one row a knot, one column a joint
          velocities: [[0.0, 0.0], [0.6, 0.9], [0.0, 0.0]]  # first and last rows 0 (at rest)
        theta_J: {joint2.x: 0.5, ...}  # θ_p, the lengths it was planned on; default θ̂_J(0)
        feed_forward: true      # φ: subtract q̇_p(τ) in y
        null_space_gain: 0.0    # k_N ≥ 0: pull toward q_p(τ) in the null space of Ĵ (n > m)
        kind: straight          # what the planner did (straight | planned): not read by the law
        planning_time: 0.004    # [s], the planner's: not read by the law
        goal: [0.5, 0.8]        # the goal configuration q_p(T*) the planner chose: not read

Floats are written with all their digits (YAML's repr of a float), so a scenario or a run
record carrying the section repeats the run exactly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np

from rled_control.config.values import (
    ConfigSection,
    Matrix,
    NonNegativeReal,
    ParameterVector,
    Vector,
)
from rled_control.controllers.parts.reference_path import JointTrajectory, ReferencePath
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext

__all__ = ["KnotsConfig", "ReferencePathConfig", "resolve_reference_path"]


class KnotsConfig(ConfigSection):
    """The knots of the joint path q_p(τ) (:class:`JointTrajectory`).

    Attributes:
        times: t_k (K,), K ≥ 2, from 0, strictly increasing; the last is T*.  # [s]
        positions: q_k (K rows of n).  # [rad] or [m]
        velocities: q̇_k (K rows of n), the first and last rows 0.  # [rad/s] or [m/s]
    """

    times: Vector
    positions: Matrix
    velocities: Matrix


class ReferencePathConfig(ConfigSection):
    """``reference_path``: the moving set-point of step 1 (module docstring).

    Attributes:
        knots: the joint path.
        theta_J: θ_p, the believed kinematic parameters the path was planned on (a list in
            the regressor's order or {name: value}); ``None``: the initial estimate θ̂_J(0).
        feed_forward: φ, subtract q̇_p(τ) in y.
        null_space_gain: k_N ≥ 0 of the null-space term (read only when n > m).
        kind: the planner's note, ``straight`` or ``planned`` (the law ignores it).
        planning_time: the planner's note, how long it took (the law ignores it).  # [s]
        goal: the planner's note, the goal configuration (the law ignores it).
        goal_residual: the planner's note, ‖h(goal, θ_p) − X_d‖: above the planner's tolerance
            where the believed arm's reach is short of X_d (the law ignores it: its offset makes
            X_r(T*) = X_d whatever the residual).  # [m]
    """

    knots: KnotsConfig
    theta_J: ParameterVector | None = None
    feed_forward: bool = True
    null_space_gain: NonNegativeReal = 0.0
    kind: Literal["straight", "planned"] | None = None
    planning_time: NonNegativeReal | None = None
    goal: Vector | None = None
    goal_residual: NonNegativeReal | None = None

    def __eq__(self, other: object) -> bool:
        """Equal when every field but the ``planning_time`` note is.

        The note is a wall time: two builds of one scenario (``scenario_from_arm`` with the
        same arguments) differ in it and in nothing the run reads.
        """
        if not isinstance(other, ReferencePathConfig):
            return NotImplemented
        mine, theirs = dict(self.__dict__), dict(other.__dict__)
        mine.pop("planning_time", None)
        theirs.pop("planning_time", None)
        return mine == theirs

    def __hash__(self) -> int:
        """A hash consistent with ``__eq__`` (the ``planning_time`` note left out)."""
        values = [
            tuple(sorted(value.items())) if isinstance(value, dict) else value
            for name, value in self.__dict__.items()
            if name != "planning_time"
        ]
        return hash((type(self), *values))


def resolve_reference_path(
    section: ReferencePathConfig | None,
    context: ResolutionContext,
    theta_J0: np.ndarray,  # noqa: N803 (paper symbol)
) -> ReferencePath | None:
    """The reference path a ``reference_path`` section describes, or ``None`` without one.

    Args:
        section: the section, or ``None``.
        context: the resolution context (the arm's n, the regressor's parameters).
        theta_J0: θ̂_J(0), the default of ``theta_J``.

    Raises:
        ConfigError: at ``reference_path.knots.<field>`` (a knot row of the wrong length,
            times not from 0 or not increasing, a path not at rest at its ends) or
            ``reference_path.theta_J``.
    """
    if section is None:
        return None
    knots = section.knots
    n = context.arm.n
    for name in ("positions", "velocities"):
        rows = getattr(knots, name)
        if len(rows) != len(knots.times) or len(rows[0]) != n:
            raise context.fail(
                f"reference_path.knots.{name}",
                f"expected {len(knots.times)} rows (one per knot time) of {n} values (one per "
                f"joint {list(context.arm.joint_names)}), got {len(rows)} of {len(rows[0])}",
            )
    theta = (
        np.asarray(theta_J0, dtype=float)
        if section.theta_J is None
        else context.parameters("reference_path.theta_J", section.theta_J)
    )
    try:
        trajectory = JointTrajectory(
            np.asarray(knots.times), np.asarray(knots.positions), np.asarray(knots.velocities)
        )
    except InvalidParameterError as error:
        raise context.fail(f"reference_path.knots.{error.name}", error.requirement) from None
    return ReferencePath(
        trajectory,
        theta,
        feed_forward=section.feed_forward,
        null_space_gain=section.null_space_gain,
    )
