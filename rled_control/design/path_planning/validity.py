r"""What a valid configuration and a valid motion are for the planner: inside the box, no collision.

A configuration is valid when it lies inside the path box (:mod:`.limits`) and no checked
link pair collides there (:class:`~rled_control.arm.collision.SelfCollisionChecker`, the
pairs of :func:`~rled_control.arm.collision.always_colliding_pairs` left out). A motion (a
straight segment in joint space, or a sampled trajectory) is checked densely: at every
configuration a step of at most :data:`RESOLUTION` apart in every joint (max-norm), both ends
included. Between two checked configurations no joint moves more than that, so a collision
is missed only where a contact lasts less than a 0.01 rad (or 0.01 m) step.

Configurations that fail are counted by what failed (a joint's limit or a link pair), so a
refusal can name the blocker that was hit most often.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from rled_control.arm.collision import LinkPair, SelfCollisionChecker
from rled_control.design.path_planning.limits import JointBox

__all__ = ["KEPT_FAILURES", "RESOLUTION", "Validity"]

#: Largest joint step between two checked configurations of a motion [rad or m].
RESOLUTION = 0.01
#: Failed configurations kept to name the blocker afterwards (the pairs are found only then).
KEPT_FAILURES = 64


class Validity:
    """The validity of configurations and motions of one plan (module docstring).

    Args:
        box: the joint box.
        checker: the self-collision checker, or ``None`` when the arm has no collision
            geometry (then only the box is checked).
        joint_names: the arm's joint names (to name a limit).

    Attributes:
        checks: configurations checked so far.
        failures: configurations kept that failed a collision check (for :meth:`blockers`).
        limit_failures: counts of ``"<joint> lower|upper"`` limit failures.
    """

    def __init__(
        self, box: JointBox, checker: SelfCollisionChecker | None, joint_names: tuple[str, ...]
    ) -> None:
        self.box = box
        self.checker = checker
        self.joint_names = joint_names
        self.checks = 0
        self.failures: list[np.ndarray] = []
        self.limit_failures: Counter[str] = Counter()
        self._collision_count = 0

    def collides(self, q: np.ndarray) -> bool:
        """Whether a checked pair collides at q (``False`` without collision geometry)."""
        if self.checker is None:
            return False
        hit = self.checker.collides(q)
        if hit:
            self._collision_count += 1
            if len(self.failures) < KEPT_FAILURES:
                self.failures.append(np.array(q, dtype=float))
        return hit

    def valid(self, q: np.ndarray) -> bool:
        """Whether q is inside the path box and free of self-collision."""
        self.checks += 1
        outside = self.box.path_violation(q)
        if outside is not None:
            joint, side = outside
            self.limit_failures[f"{self.joint_names[joint]} {side}"] += 1
            return False
        return not self.collides(q)

    def first_invalid(self, configurations: np.ndarray) -> int | None:
        """The index of the first invalid row of (k, n), or ``None``."""
        for index, q in enumerate(configurations):
            if not self.valid(q):
                return index
        return None

    def segment(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Configurations along the straight line start → end, at most RESOLUTION apart, (k, n)."""
        steps = max(1, int(np.ceil(float(np.max(np.abs(end - start))) / RESOLUTION)))
        s = np.linspace(0.0, 1.0, steps + 1)[:, None]
        return np.asarray(start + s * (end - start))

    def segment_free(self, start: np.ndarray, end: np.ndarray) -> bool:
        """Whether the straight line start → end is valid at the resolution."""
        return self.first_invalid(self.segment(start, end)) is None

    def pairs_at(self, q: np.ndarray) -> tuple[LinkPair, ...]:
        """The link pairs in collision at q (``()`` without collision geometry)."""
        return () if self.checker is None else self.checker.in_collision(q)

    def blockers(self) -> tuple[list[LinkPair], list[str]]:
        """The colliding pairs of the kept failures and the limits hit, most frequent first."""
        pairs: Counter[LinkPair] = Counter()
        for q in self.failures:
            pairs.update(self.pairs_at(q))
        return [pair for pair, _ in pairs.most_common()], [
            limit for limit, _ in self.limit_failures.most_common()
        ]

    def describe_blockers(self) -> tuple[str, list[LinkPair]]:
        """Words for what failed most often, and the pairs, for a refusal."""
        pairs, limits = self.blockers()
        parts = []
        if pairs:
            listed = ", ".join(f"{a}-{b}" for a, b in pairs[:4])
            parts.append(
                f"self-collision of {listed} (in {self._collision_count} of "
                f"{self.checks} configurations checked)"
            )
        if limits:
            parts.append("the joint limits with the margin: " + ", ".join(limits[:4]))
        return ("; ".join(parts) if parts else "nothing found invalid"), pairs
