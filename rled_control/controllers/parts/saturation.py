r"""Saturated error functions s(e) and their potentials S(e) (Liu & Poignet, before eq. 16).

The SP-ID law feeds the task-space error through a saturated function ``s`` (eq. 9). Each
function here is the derivative of a scalar potential ``S`` with the properties the paper's
stability proof needs (listed before its eq. 16):

1. :math:`S(0) = 0` and :math:`S(e) > 0` for :math:`e \ne 0`;
2. :math:`S` is twice continuously differentiable, :math:`s = dS/de` is strictly increasing
   for :math:`|e| < \gamma` and saturated (bounded: constant, or asymptotically constant)
   beyond;
3. :math:`S(e) \ge c\, s(e)^2` for some :math:`c > 0` (eq. 16).

Property 3 holds with :math:`c = 1 / (2 \sup s')` for any such function, since

.. math::

    \tfrac12 s(e)^2 = \int_0^e s\, s'\, d\epsilon \le \sup s' \int_0^e s\, d\epsilon
    = \sup s'\; S(e).

All functions act elementwise on arrays (one scalar function per task axis).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rled_control.errors import InvalidParameterError, RLEDControlError

FloatArray = NDArray[np.float64]

_LN2 = math.log(2.0)


class UnknownSaturationError(RLEDControlError, KeyError):
    """A saturation function name is not registered; lists the valid names."""

    def __init__(self, name: str, available: tuple[str, ...]) -> None:
        self.name = name
        self.available = available
        super().__init__(
            f"saturation function '{name}' does not exist. Available: {list(available)}"
        )

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class SaturationFunction(ABC):
    """A saturated function s(e) = dS/de with potential S(e), applied elementwise.

    Subclasses are immutable descriptions; every method accepts a scalar or an array and
    returns an array of the same shape.
    """

    #: registry name used by :func:`get_saturation`
    name: ClassVar[str] = ""

    @abstractmethod
    def s(self, e: ArrayLike) -> FloatArray:
        """Evaluate the saturated function at e (same unit as e)."""

    @abstractmethod
    def S(self, e: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Evaluate the potential at e: the integral of s from 0, zero at 0, positive elsewhere."""

    @abstractmethod
    def s_prime(self, e: ArrayLike) -> FloatArray:
        """The derivative ds/de (≥ 0; > 0 inside the unsaturated region)."""

    def s_and_prime(self, e: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Both s(e) and s'(e) (one call on the controller's hot path)."""
        return self.s(e), self.s_prime(e)

    @property
    def c(self) -> float:
        """A constant c > 0 with S(e) ≥ c s(e)² for all e (eq. 16): 1 / (2 sup s')."""
        return 0.5 / self.max_slope

    @property
    @abstractmethod
    def max_slope(self) -> float:
        """Sup s'(e)."""

    @property
    @abstractmethod
    def threshold(self) -> float:
        """γ: s is strictly increasing for |e| < γ and saturated beyond (``inf`` for tanh)."""

    @property
    @abstractmethod
    def bound(self) -> float:
        """The saturation level sup |s(e)|."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description ``{"name": ..., <parameters>}``, inverse of get_saturation."""
        return {"name": self.name, **dataclasses.asdict(self)}


@dataclass(frozen=True)
class Tanh(SaturationFunction):
    r"""The hyperbolic tangent, the paper-reproduction default (DESIGN A6).

    .. math::

        s(e) = \tanh e, \qquad S(e) = \ln\cosh e, \qquad s'(e) = 1 - \tanh^2 e.

    s is strictly increasing everywhere (γ = ∞) and bounded by 1, i.e. saturated
    asymptotically. sup s' = 1, so eq. (16) holds with c = 1/2 (tight as e → 0).
    """

    name: ClassVar[str] = "tanh"

    def s(self, e: ArrayLike) -> FloatArray:
        """The hyperbolic tangent tanh(e)."""
        return np.tanh(np.asarray(e, dtype=float))

    def S(self, e: ArrayLike) -> FloatArray:  # noqa: N802
        """The potential ln cosh e, evaluated as |e| + ln(1 + e^{-2|e|}) - ln 2 (no overflow)."""
        a = np.abs(np.asarray(e, dtype=float))
        return np.asarray(a + np.log1p(np.exp(-2.0 * a)) - _LN2)

    def s_prime(self, e: ArrayLike) -> FloatArray:
        """The slope 1 - tanh²(e)."""
        t = np.tanh(np.asarray(e, dtype=float))
        return np.asarray(1.0 - t * t)

    def s_and_prime(self, e: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """tanh(e) and 1 - tanh²(e), sharing one tanh evaluation."""
        t = np.tanh(e)
        return t, 1.0 - t * t

    @property
    def max_slope(self) -> float:
        """Sup s' = s'(0) = 1."""
        return 1.0

    @property
    def threshold(self) -> float:
        """γ = ∞ (strictly increasing everywhere)."""
        return math.inf

    @property
    def bound(self) -> float:
        """Sup |tanh| = 1."""
        return 1.0


@dataclass(frozen=True)
class LinearSaturation(SaturationFunction):
    r"""Linear near zero, a C¹ quadratic knee, then constant beyond γ (a smooth clamp).

    With knee start :math:`a = \kappa\gamma` (``knee`` = κ ∈ (0, 1)), knee width
    :math:`w = \gamma - a` and :math:`d = |e| - a`:

    .. math::

        s(e) = \operatorname{sign}(e) \begin{cases}
            |e| & |e| \le a \\
            a + d - d^2 / (2w) & a < |e| < \gamma \\
            \bar s = (a + \gamma)/2 & |e| \ge \gamma
        \end{cases}

    so s' falls linearly from 1 to 0 across the knee (s is C¹, S is C²), s is strictly
    increasing for |e| < γ and exactly saturated at ±s̄ beyond: the shape of the paper's
    Fig. 1. S is the integral (quadratic, cubic across the knee, then linear). sup s' = 1,
    so eq. (16) holds with c = 1/2.

    Attributes:
        gamma: saturation threshold γ > 0 [unit of e, e.g. m].
        knee: fraction of γ where the linear part ends, 0 < knee < 1.
    """

    gamma: float = 0.1  # [unit of e]
    knee: float = 0.5

    name: ClassVar[str] = "linear_saturation"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma", float(self.gamma))
        object.__setattr__(self, "knee", float(self.knee))
        if not (math.isfinite(self.gamma) and self.gamma > 0.0):
            raise InvalidParameterError("gamma", self.gamma, "must be finite and > 0")
        if not (0.0 < self.knee < 1.0):
            raise InvalidParameterError("knee", self.knee, "must satisfy 0 < knee < 1")

    def _split(self, e: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:
        """Return |e|, the linear part min(|e|, a), the knee depth d ∈ [0, w], a and w."""
        a = self.knee * self.gamma
        w = self.gamma - a
        magnitude = np.abs(np.asarray(e, dtype=float))
        return magnitude, np.minimum(magnitude, a), np.clip(magnitude - a, 0.0, w), a, w

    def s(self, e: ArrayLike) -> FloatArray:
        """The smooth clamp at e."""
        _, r, d, _, w = self._split(e)
        return np.asarray(np.sign(e) * (r + d - d * d / (2.0 * w)))

    def S(self, e: ArrayLike) -> FloatArray:  # noqa: N802
        """The potential ∫₀^|e| s (quadratic, cubic across the knee, then linear)."""
        magnitude, r, d, a, w = self._split(e)
        beyond = np.maximum(magnitude - self.gamma, 0.0)
        return np.asarray(
            0.5 * r * r + a * d + 0.5 * d * d - d**3 / (6.0 * w) + self.bound * beyond
        )

    def s_prime(self, e: ArrayLike) -> FloatArray:
        """The slope: 1 for |e| ≤ a, falling linearly to 0 across the knee, 0 beyond γ."""
        _, _, d, _, w = self._split(e)
        return np.asarray(1.0 - d / w)

    @property
    def max_slope(self) -> float:
        """Sup s' = 1."""
        return 1.0

    @property
    def threshold(self) -> float:
        """γ."""
        return self.gamma

    @property
    def bound(self) -> float:
        """s̄ = (a + γ)/2 = γ (1 + knee) / 2."""
        return 0.5 * self.gamma * (1.0 + self.knee)


#: registry: name -> class
SATURATIONS: dict[str, type[SaturationFunction]] = {
    Tanh.name: Tanh,
    LinearSaturation.name: LinearSaturation,
}


def get_saturation(name: str, **params: float) -> SaturationFunction:
    """Build a saturation function from its registry name and parameters.

    Args:
        name: one of :data:`SATURATIONS` (``"tanh"``, ``"linear_saturation"``).
        **params: the function's parameters (``gamma``, ``knee`` for linear_saturation).

    Raises:
        UnknownSaturationError: unknown ``name`` (lists the valid names).
        InvalidParameterError: a parameter the function does not take, or a bad value.
    """
    try:
        cls = SATURATIONS[name]
    except KeyError:
        raise UnknownSaturationError(name, tuple(SATURATIONS)) from None
    accepted = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise InvalidParameterError(
            f"{name} parameters",
            params,
            f"unknown {unknown}; {name} takes {accepted if accepted else 'no parameters'}",
        )
    return cls(**params)
