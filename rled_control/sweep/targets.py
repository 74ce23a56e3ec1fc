"""Reachable targets for a sweep, drawn from random configurations of the true arm.

A target is the tip position :math:`X_d = h(q)` of a configuration q drawn uniformly inside the
joint limits (±π where a joint has none), :data:`LIMIT_MARGIN` of each range away from the
limits: it is reachable within the limits by construction, and the arm is not asked to end
on a limit. A draw closer than :data:`TARGET_MIN_DISTANCE` to the tip's start position is
skipped (it would count as reached without a move). The draws are seeded and sequential, so
asking for more targets keeps the first ones.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rled_control.errors import RLEDControlError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

#: Smallest distance of a drawn target from the tip's start position [m]: 50 times the 1 mm
#: band a run is judged on, so that every target asks for a move.
TARGET_MIN_DISTANCE = 0.05
#: Fraction of each joint's range kept clear of its limits in a drawn configuration (the
#: margin of :func:`rled_control.design.from_arm.start_configuration`).
LIMIT_MARGIN = 0.1
#: Configurations drawn per requested target before giving up.
DRAWS_PER_TARGET = 1000


class TargetDrawError(RLEDControlError, ValueError):
    """No configuration puts the tip far enough from its start (a tiny workspace).

    Attributes:
        found: how many targets were found.
        wanted: how many were asked for.
    """

    def __init__(self, found: int, wanted: int) -> None:
        self.found = found
        self.wanted = wanted
        super().__init__(
            f"found only {found} of {wanted} targets at least {TARGET_MIN_DISTANCE} m from the "
            f"tip's start in {DRAWS_PER_TARGET * wanted} random configurations; give the "
            "targets as a list instead"
        )


def draw_targets(
    arm: ArmModel, start_position: np.ndarray, count: int, seed: int
) -> tuple[tuple[float, ...], ...]:
    """``count`` reachable targets X_d (one value per task axis each) for ``arm``.

    Args:
        arm: the true arm.
        start_position: the tip's position at q(0).  # [m]
        count: how many targets.
        seed: seed of the configurations.

    Raises:
        TargetDrawError: too few configurations put the tip far enough from the start.
    """
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    margin = LIMIT_MARGIN * (upper - lower)
    rng = np.random.default_rng(seed)
    start = np.asarray(start_position, dtype=float)
    targets: list[tuple[float, ...]] = []
    for _ in range(DRAWS_PER_TARGET * count):
        position = arm.position(rng.uniform(lower + margin, upper - margin))
        if np.linalg.norm(position - start) >= TARGET_MIN_DISTANCE:
            targets.append(tuple(float(x) for x in position))
            if len(targets) == count:
                return tuple(targets)
    raise TargetDrawError(len(targets), count)
