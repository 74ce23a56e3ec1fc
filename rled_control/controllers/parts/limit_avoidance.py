r"""Joint-limit avoidance for the SP-ID law: a barrier potential that acts only near a limit.

This is an **extension of the paper's law** (Liu & Poignet have no joint limits). It adds a
joint-space potential :math:`k_p \mathcal B(q)` to the task potential
:math:`k_p \sum_i S_i(e_i)` of (18), so that everywhere the law uses the task gradient
:math:`\hat J^T(q) s(e)` it uses the gradient of the sum,

.. math::

    p(q, e) = \hat J^T(q)\, s(e) + \nabla \mathcal B(q),

in (9), (10), (11) and (13); (12) and (36)-(40) are unchanged. ``docs/DESIGN.md`` (section
"Joint-limit avoidance") gives the Lyapunov argument: V₁ of (18) gains
:math:`k_p \mathcal B(q) \ge 0`, the cross term becomes :math:`\alpha \dot q^T M p`, (13)'s
cancellation (28) carries over because the barrier torque passes through
:math:`K_N \hat K_N^{-1}` exactly as the task torque does, and LaSalle gives convergence to
:math:`\dot q = 0, v = 0, p = 0`: the target when the final configuration lies outside every
barrier zone, otherwise a rest where the barrier holds the arm off its limit.

The barrier is separable and zero outside a zone of width :math:`\rho_j` inside each finite
limit. With :math:`d_j` the depth into the zone (:math:`q_j - (\bar q_j - \rho_j)` near the
upper limit, :math:`(\underline q_j + \rho_j) - q_j` near the lower one, 0 elsewhere):

.. math::

    \mathcal B_j = \frac{\mu_j \rho_j}{3} \left(\frac{d_j}{\rho_j}\right)^3, \qquad
    \partial_j \mathcal B = \pm \mu_j \left(\frac{d_j}{\rho_j}\right)^2, \qquad
    \partial_j^2 \mathcal B = \frac{2 \mu_j d_j}{\rho_j^2},

(+ near the upper limit): C² at the zone's edge, with a curvature bounded inside the limits
(needed by the bound (25) on :math:`\dot p`) and, inside the limits (:math:`d_j \le \rho_j`),
:math:`\mathcal B_j \ge (\rho_j / 3\mu_j)(\partial_j \mathcal B)^2` (the counterpart of (16),
needed by (19)). :math:`\mu_j` is in the units of
:math:`\hat J^T s`: at the limit the barrier's share of the velocity reference
:math:`-\alpha p` is :math:`\alpha \mu_j`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.errors import InvalidParameterError

__all__ = ["BarrierTerms", "LimitAvoidance"]


class BarrierTerms(NamedTuple):
    """The barrier's gradient and curvature at a configuration.

    Attributes:
        gradient: ∇𝓑(q) (n,) (or (N, n) for a batch).
        curvature: diag ∇²𝓑(q) (n,) (or (N, n)); the Hessian is diagonal.
    """

    gradient: np.ndarray
    curvature: np.ndarray


def _row(name: str, value: ArrayLike, n: int | None = None) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.ndim != 1 or (n is not None and array.shape != (n,)):
        raise InvalidParameterError(name, value, f"must be 1-D of length {n or 'n'}")
    if np.any(np.isnan(array)):
        raise InvalidParameterError(name, value, "must not contain NaN")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class LimitAvoidance:
    """The barrier of the module docstring, one zone inside each finite joint limit.

    Attributes:
        lower: lower joint limits (n,), ``-inf`` where none. [rad] or [m]
        upper: upper joint limits (n,), ``+inf`` where none. [rad] or [m]
        width: ρ_j (n,), > 0 and at most half the range. [rad] or [m]
        strength: μ_j (n,), >= 0, in the units of Ĵᵀ s(e).

    Raises:
        InvalidParameterError: shapes differ, NaN, lower >= upper, a width that is not
            positive or exceeds half the joint's range, or a negative strength.
    """

    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray
    strength: np.ndarray
    _upper_edge: np.ndarray = field(init=False, repr=False)
    _lower_edge: np.ndarray = field(init=False, repr=False)
    _inverse_width: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lower = _row("lower", self.lower)
        n = lower.size
        upper = _row("upper", self.upper, n)
        width = _row("width", self.width, n)
        strength = _row("strength", self.strength, n)
        if not np.all(lower < upper):
            raise InvalidParameterError(
                "lower/upper", (lower.tolist(), upper.tolist()), "every lower limit must be < upper"
            )
        if not (np.all(np.isfinite(width)) and np.all(width > 0.0)):
            raise InvalidParameterError("width", width.tolist(), "must be positive and finite")
        span = upper - lower
        if np.any(np.isfinite(span) & (width > 0.5 * span)):
            raise InvalidParameterError(
                "width", width.tolist(), f"must be at most half of each joint range {span.tolist()}"
            )
        if not (np.all(np.isfinite(strength)) and np.all(strength >= 0.0)):
            raise InvalidParameterError("strength", strength.tolist(), "must be >= 0 and finite")
        for name, value in (("lower", lower), ("upper", upper)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "strength", strength)
        # zone edges; a side without a limit (±inf) is never entered
        object.__setattr__(self, "_upper_edge", upper - width)
        object.__setattr__(self, "_lower_edge", lower + width)
        object.__setattr__(self, "_inverse_width", 1.0 / width)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lower.size)

    def inside_zone(self, q: np.ndarray) -> bool:
        """Whether any joint of q (n,) lies in a barrier zone (cheap hot-path test)."""
        return bool(np.any(q > self._upper_edge) or np.any(q < self._lower_edge))

    def _depths(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """d_j/ρ_j into the upper and the lower zones (0 outside), same shape as q."""
        position = np.asarray(q, dtype=float)
        above = np.maximum(position - self._upper_edge, 0.0) * self._inverse_width
        below = np.maximum(self._lower_edge - position, 0.0) * self._inverse_width
        return above, below

    def terms(self, q: ArrayLike) -> BarrierTerms:
        """∇𝓑 and diag ∇²𝓑 at q, (n,) or a batch (N, n) (module docstring)."""
        above, below = self._depths(q)
        gradient = self.strength * (above * above - below * below)
        curvature = 2.0 * self.strength * (above + below) * self._inverse_width
        return BarrierTerms(gradient, curvature)

    def potential(self, q: ArrayLike) -> np.ndarray:
        """𝓑(q) = Σ_j 𝓑_j (scalar, or (N,) for a batch)."""
        above, below = self._depths(q)
        each = self.strength * self.width / 3.0 * (above**3 + below**3)
        return np.asarray(np.sum(each, axis=-1))

    def to_dict(self) -> dict[str, list[float | None]]:
        """JSON-able form (``None`` for an infinite limit)."""

        def listed(values: np.ndarray) -> list[float | None]:
            return [float(v) if np.isfinite(v) else None for v in values]

        return {
            "lower": listed(self.lower),
            "upper": listed(self.upper),
            "width": self.width.tolist(),
            "strength": self.strength.tolist(),
        }

    def __repr__(self) -> str:
        return f"LimitAvoidance(n={self.n}, width={self.width.tolist()})"
