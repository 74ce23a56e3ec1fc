"""The planner's result: a time-parametrised joint path and how it was found."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rled_control.controllers.parts.reference_path import JointTrajectory
from rled_control.design.path_planning.limits import PathLimits
from rled_control.errors import InvalidParameterError

__all__ = ["PATH_KINDS", "PlannedPath"]

#: ``"straight"``: the straight line q0 → goal in joint space; ``"planned"``: RRT-Connect's.
PATH_KINDS = ("straight", "planned")


@dataclass(frozen=True)
class PlannedPath:
    r"""A joint path from q0 to a goal configuration on the believed model, timed.

    Attributes:
        trajectory: q_p(τ), the timed path (cubic Hermite knots, at rest at both ends).
        kind: one of :data:`PATH_KINDS`.
        goal: q_goal (n,), the last knot: :math:`h(q_{goal}, \hat\theta_J(0)) \approx X_d`
            [rad or m].
        goal_residual: ‖h(q_goal, θ̂_J(0)) − X_d‖ [m]: within the planner's tolerance, or up
            to its ``reach_bound`` where the believed arm's reach is short (:mod:`.goal`).
        planning_time: the wall time of the whole plan (IK, path, timing, checks) [s].
        collision_checked: whether self-collision was checked (``False``: the arm has no
            collision geometry, and only the joint box was).
        waypoints: the geometric joint path (k, n), q0 first, q_goal last [rad or m].
        limits: the rate limits the path was timed under.
        ignored_pairs: link pairs left unchecked because the start was allowed in collision
            with them (``()`` otherwise).
        clearance: the least distance the path keeps between checked link pairs (but those
            closer than it at q0), 0 for contact only [m].
    """

    trajectory: JointTrajectory
    kind: str
    goal: np.ndarray
    goal_residual: float
    planning_time: float
    collision_checked: bool
    waypoints: np.ndarray
    limits: PathLimits
    ignored_pairs: tuple[tuple[str, str], ...] = ()
    clearance: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in PATH_KINDS:
            raise InvalidParameterError("kind", self.kind, f"must be one of {list(PATH_KINDS)}")
        goal = np.array(self.goal, dtype=float).reshape(-1)
        waypoints = np.array(self.waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[1] != goal.size or len(waypoints) < 2:
            raise InvalidParameterError(
                "waypoints", list(waypoints.shape), f"must be (k ≥ 2, {goal.size})"
            )
        for value in (goal, waypoints):
            value.setflags(write=False)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "waypoints", waypoints)
        object.__setattr__(
            self, "ignored_pairs", tuple((str(a), str(b)) for a, b in self.ignored_pairs)
        )

    @property
    def end_time(self) -> float:
        """T*, the time the path arrives [s]."""
        return self.trajectory.end_time

    def to_dict(self) -> dict[str, Any]:
        """Plain values (for YAML and JSON); :meth:`from_dict` reads them back exactly."""
        return {
            "kind": self.kind,
            "goal": self.goal.tolist(),
            "goal_residual": float(self.goal_residual),
            "planning_time": float(self.planning_time),
            "collision_checked": bool(self.collision_checked),
            "waypoints": self.waypoints.tolist(),
            "limits": self.limits.to_dict(),
            "ignored_pairs": [list(pair) for pair in self.ignored_pairs],
            "clearance": float(self.clearance),
            "trajectory": self.trajectory.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlannedPath:
        """The inverse of :meth:`to_dict`."""
        return cls(
            trajectory=JointTrajectory.from_dict(data["trajectory"]),
            kind=str(data["kind"]),
            goal=np.asarray(data["goal"], dtype=float),
            goal_residual=float(data["goal_residual"]),
            planning_time=float(data["planning_time"]),
            collision_checked=bool(data["collision_checked"]),
            waypoints=np.asarray(data["waypoints"], dtype=float),
            limits=PathLimits.from_dict(data["limits"]),
            ignored_pairs=tuple(tuple(pair) for pair in data.get("ignored_pairs", ())),
            clearance=float(data.get("clearance", 0.0)),
        )
