r"""The metric-shaped velocity reference evaluated for the law's step and batch forms.

A :class:`~rled_control.controllers.parts.velocity_shaping.VelocityShaping` bound to the law's
barrier (whose zones give Ĝ) and α: :meth:`BoundShaping.offset` returns
:math:`\alpha p_S = \alpha(\varrho d - \hat J^T s(e))`, the term the step form
(:mod:`~rled_control.controllers.desired_current.step`) and the batch form
(:mod:`~rled_control.controllers.desired_current.batch`) add to y after the path's terms. The
equations are in :mod:`rled_control.controllers.parts.velocity_shaping`; the oracle
(:mod:`~rled_control.controllers.desired_current.reference`) writes them again plainly.
"""

from __future__ import annotations

import numpy as np

from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.velocity_shaping import VelocityShaping, zone_depth
from rled_control.errors import InvalidParameterError

__all__ = ["BoundShaping", "bind_shaping", "check_limit_avoidance"]


class BoundShaping:
    """A velocity shaping bound to the law's barrier and α (module docstring)."""

    def __init__(
        self, shaping: VelocityShaping, barrier: LimitAvoidance | None, alpha: float
    ) -> None:
        self.shaping = shaping
        self._barrier = barrier if shaping.metric_gain > 0.0 else None
        self._alpha = float(alpha)

    def offset(self, J: np.ndarray, s: np.ndarray, q: np.ndarray) -> np.ndarray:
        """α p_S at one sample (J (m, n)) or a batch (J (N, m, n), s (N, m), q (N, n))."""
        p_S = self.shaping.shaped(J, s, zone_depth(self._barrier, q), self._alpha)
        offset: np.ndarray = self._alpha * p_S
        return offset


def bind_shaping(
    shaping: VelocityShaping | None, barrier: LimitAvoidance | None, alpha: float
) -> BoundShaping | None:
    """The shaping bound to the law, ``None`` without one.

    Raises:
        InvalidParameterError: ``velocity_shaping`` is not a VelocityShaping.
    """
    if shaping is None:
        return None
    if not isinstance(shaping, VelocityShaping):
        raise InvalidParameterError(
            "velocity_shaping",
            shaping,
            "must be a rled_control.controllers.parts.velocity_shaping.VelocityShaping",
        )
    return BoundShaping(shaping, barrier, alpha)


def check_limit_avoidance(barrier: LimitAvoidance | None, n: int) -> None:
    """Refuse a barrier that is not a LimitAvoidance for n joints (the law's, and Ĝ's zones).

    Raises:
        InvalidParameterError: naming ``limit_avoidance`` and what it must be.
    """
    if barrier is not None and (not isinstance(barrier, LimitAvoidance) or barrier.n != n):
        raise InvalidParameterError(
            "limit_avoidance",
            barrier,
            "must be a rled_control.controllers.parts.limit_avoidance.LimitAvoidance"
            f" for n = {n} joints",
        )
