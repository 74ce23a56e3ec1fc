"""Errors of the path planner on the believed model (:mod:`rled_control.design.path_planning`).

A plan is refused before any simulation, with the reason and what blocked it:
:class:`PathPlanningError` (no goal configuration, every goal in self-collision, no
collision-free path within the budget, a start outside the joint limits) and its subclass
:class:`StartInCollisionError` (the start itself is in self-collision).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from rled_control.errors.base import RLEDControlError

__all__ = ["PLANNING_REASONS", "PathPlanningError", "StartInCollisionError"]

#: The reasons a plan is refused, and what each means.
PLANNING_REASONS = {
    "start_outside_limits": "the start q0 lies outside the joint limits",
    "start_in_collision": "the start q0 is in self-collision",
    "ik": "no goal configuration reaches X_d within the tolerance inside the limits and margin",
    "goal_collision": "every goal configuration found is in self-collision",
    "no_path": "no collision-free joint path to a goal was found within the planning budget",
    "trajectory": "the time-parametrised path leaves the limits or collides between samples",
}


class PathPlanningError(RLEDControlError, ValueError):
    """No joint path from q0 to X_d on the believed model: the plan is refused.

    Attributes:
        reason: one key of :data:`PLANNING_REASONS`.
        blocker: what blocked it, in words (the colliding link pairs, the joint limit, the
            smallest residual found, ...).
        q0: the start [rad or m].
        target: X_d [m].
        pairs: the link pairs that blocked it, most frequent first (``()`` when the blocker
            is not a collision).
    """

    def __init__(
        self,
        reason: str,
        blocker: str,
        q0: Iterable[float],
        target: Iterable[float],
        pairs: Sequence[tuple[str, str]] = (),
        valid: str = "",
    ) -> None:
        if reason not in PLANNING_REASONS:  # a programming error, not a user's
            raise KeyError(f"unknown planning reason {reason!r}; one of {list(PLANNING_REASONS)}")
        self.reason = reason
        self.blocker = blocker
        self.q0 = tuple(float(v) for v in q0)
        self.target = tuple(float(v) for v in target)
        self.pairs = tuple((str(a), str(b)) for a, b in pairs)
        self.valid = valid
        start = "[" + ", ".join(f"{v:.4g}" for v in self.q0) + "]"
        goal = "[" + ", ".join(f"{v:.4g}" for v in self.target) + "]"
        text = (
            f"path planning refused ({reason}) from q0 = {start} to X_d = {goal}: "
            f"{PLANNING_REASONS[reason]}; blocked by {blocker}"
        )
        super().__init__(text + (f"; {valid}" if valid else ""))


class StartInCollisionError(PathPlanningError):
    """The start q0 is in self-collision (pass ``allow_start_collision=True`` to plan anyway).

    Attributes:
        pairs: the link pairs in collision at q0.
    """

    def __init__(
        self, q0: Iterable[float], target: Iterable[float], pairs: Sequence[tuple[str, str]]
    ) -> None:
        listed = ", ".join(f"{a}-{b}" for a, b in pairs)
        super().__init__(
            "start_in_collision",
            f"the link pairs {listed}",
            q0,
            target,
            pairs,
            valid=(
                "give a collision-free start, or allow it (allow_start_collision=True, "
                "--allow-start-collision): the plan then leaves these pairs unchecked"
            ),
        )
