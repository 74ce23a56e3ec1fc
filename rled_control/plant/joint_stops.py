r"""Hard stops at the joints' position limits: a unilateral spring-damper past each limit.

The paper's plant (4) has no joint limits. A real arm has mechanical stops, and a URDF states
their positions. :class:`JointStops` adds, for every joint with a finite limit, a contact
torque that acts *only past the limit* and never pulls the joint back towards it:

.. math::

    \delta_j = \max(q_j - \bar q_j,\ \underline q_j - q_j,\ 0), \qquad
    F_j = \max\left(0,\ k_j \delta_j + c_j \dot\delta_j\right), \qquad
    \tau_{\mathrm{stop}, j} = -\operatorname{sign}_j F_j,

where :math:`\delta_j` is the penetration past the limit, :math:`\dot\delta_j` its rate
(:math:`\dot q_j` past the upper limit, :math:`-\dot q_j` past the lower one) and
:math:`\operatorname{sign}_j` is +1 past the upper and −1 past the lower limit. The plant's
equation of motion becomes :math:`M\ddot q + (B + C)\dot q + g = K_N I + \tau_{\mathrm{stop}}`.

**Energy.** The stop stores :math:`E_{\mathrm{stop}} = \sum_j \tfrac12 k_j \delta_j^2` and
dissipates

.. math::

    D_{\mathrm{stop}} = \sum_j \left(F_j \dot\delta_j - k_j \delta_j \dot\delta_j\right) \ge 0

(:math:`c_j\dot\delta_j^2` while the damper pushes; :math:`-k_j \delta_j\dot\delta_j > 0` while
the joint leaves the stop faster than the spring would push it, the clamp at zero), so with
:math:`K_E = K_N` the plant's balance reads
:math:`\tfrac{d}{dt}(T + P + \tfrac12 I^T L I + E_{\mathrm{stop}}) = u^T I - I^T R I
- \dot q^T B \dot q - D_{\mathrm{stop}}`.

**Stiffness rule** (:meth:`JointStops.from_arm`): the stop's natural frequency is at most
:data:`STOP_FREQUENCY` and it is critically damped, both at the joint's *lightest* effective
inertia over a seeded sample of configurations, :math:`\mu_j = \min_q 1/(M^{-1}(q))_{jj}`:

.. math::

    k_j = \omega_s^2 \mu_j, \qquad c_j = 2 \omega_s \mu_j,

so the contact's eigenvalues never exceed :math:`\omega_s` (a 1 kHz RK4 step resolves them,
:math:`h\omega_s = 0.4`) and a joint that hits its stop at speed :math:`\dot q` penetrates
about :math:`\dot q / \omega_s` (2.5 mrad at 1 rad/s); under a static torque τ it rests
:math:`\tau / k_j` past the limit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = ["STOP_FREQUENCY", "JointStops"]

#: Largest natural frequency ω_s of a stop, at the joint's lightest effective inertia [rad/s].
STOP_FREQUENCY = 400.0  # [rad/s]
#: Number of seeded configurations the stiffness rule evaluates the inertia on.
INERTIA_SAMPLE_COUNT = 32


def _vector(name: str, value: ArrayLike, n: int, *, allow_inf: bool) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != (n,):
        raise InvalidParameterError(name, value, f"must have shape ({n},), got {array.shape}")
    if np.any(np.isnan(array)) or (not allow_inf and not np.all(np.isfinite(array))):
        raise InvalidParameterError(name, value, "entries must be numbers (finite here)")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class JointStops:
    """Unilateral spring-damper stops at the joint limits (module docstring).

    Attributes:
        lower: lower limits (n,), ``-inf`` where a joint has none. [rad] or [m]
        upper: upper limits (n,), ``+inf`` where a joint has none, > ``lower``. [rad] or [m]
        stiffness: k_j (n,), > 0. [N·m/rad] or [N/m]
        damping: c_j (n,), >= 0. [N·m·s/rad] or [N·s/m]

    Raises:
        InvalidParameterError: mismatched shapes, NaN, ``lower >= upper``, a non-positive
            stiffness or a negative damping.
    """

    lower: np.ndarray
    upper: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    def __post_init__(self) -> None:
        n = int(np.size(self.lower))
        lower = _vector("lower", self.lower, n, allow_inf=True)
        upper = _vector("upper", self.upper, n, allow_inf=True)
        if not np.all(lower < upper):
            raise InvalidParameterError(
                "lower/upper", (lower.tolist(), upper.tolist()), "every lower limit must be < upper"
            )
        stiffness = _vector("stiffness", self.stiffness, n, allow_inf=False)
        damping = _vector("damping", self.damping, n, allow_inf=False)
        if not np.all(stiffness > 0.0):
            raise InvalidParameterError("stiffness", stiffness.tolist(), "must be > 0")
        if not np.all(damping >= 0.0):
            raise InvalidParameterError("damping", damping.tolist(), "must be >= 0")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "damping", damping)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lower.size)

    @property
    def limited(self) -> np.ndarray:
        """Whether each joint has at least one finite limit (n,) bool."""
        return np.isfinite(self.lower) | np.isfinite(self.upper)

    @classmethod
    def from_arm(
        cls, arm: ArmModel, *, frequency: float = STOP_FREQUENCY, seed: int = 0
    ) -> JointStops | None:
        """Stops at the arm's URDF limits by the stiffness rule of the module docstring.

        Returns:
            The stops, or ``None`` when no joint of the chain has a finite limit.
        """
        lower = np.asarray(arm.lower_limits, dtype=float)
        upper = np.asarray(arm.upper_limits, dtype=float)
        if not np.any(np.isfinite(lower) | np.isfinite(upper)):
            return None
        if not (np.isfinite(frequency) and frequency > 0.0):
            raise InvalidParameterError("frequency", frequency, "must be > 0 and finite [rad/s]")
        box_low = np.where(np.isfinite(lower), lower, -np.pi)
        box_high = np.where(np.isfinite(upper), upper, np.pi)
        rng = np.random.default_rng(seed)
        sample = rng.uniform(box_low, box_high, size=(INERTIA_SAMPLE_COUNT, arm.n))
        inverse_diagonal = np.max(
            [np.diag(np.linalg.inv(arm.mass_matrix(q))) for q in sample], axis=0
        )
        lightest = 1.0 / inverse_diagonal  # μ_j [kg·m²] or [kg]
        return cls(
            lower=lower,
            upper=upper,
            stiffness=frequency**2 * lightest,
            damping=2.0 * frequency * lightest,
        )

    def penetration(self, q: ArrayLike) -> np.ndarray:
        """δ (…, n): how far each joint is past its limit (0 inside). [rad] or [m]."""
        position = np.asarray(q, dtype=float)
        return np.maximum(np.maximum(position - self.upper, self.lower - position), 0.0)

    def torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray | None:
        """τ_stop (n,) of the module docstring, or ``None`` when no joint is past a limit.

        ``None`` lets the plant skip the term on the hot path (the usual case).
        """
        above = q > self.upper
        below = q < self.lower
        if not (above.any() or below.any()):
            return None
        # penetration δ and its rate δ̇, signed outward: +1 past the upper, −1 past the lower
        outward = above.astype(float) - below.astype(float)
        depth = np.where(above, q - self.upper, np.where(below, self.lower - q, 0.0))
        rate = outward * qd
        force = np.maximum(self.stiffness * depth + self.damping * rate, 0.0)
        return -outward * force

    def energy(self, q: ArrayLike) -> float:
        """E_stop = Σ ½ k_j δ_j², the energy stored in the stops [J]."""
        depth = self.penetration(q)
        return float(0.5 * np.dot(self.stiffness * depth, depth))

    def dissipation(self, q: ArrayLike, qd: ArrayLike) -> float:
        """D_stop = Σ (F_j δ̇_j − k_j δ_j δ̇_j) ≥ 0, the power the stops dissipate [W]."""
        position = np.asarray(q, dtype=float)
        velocity = np.asarray(qd, dtype=float)
        above = position > self.upper
        below = position < self.lower
        outward = above.astype(float) - below.astype(float)
        depth = self.penetration(position)
        rate = outward * velocity
        force = np.maximum(self.stiffness * depth + self.damping * rate, 0.0)
        return float(np.sum(force * rate - self.stiffness * depth * rate))

    def to_dict(self) -> dict[str, list[float | None]]:
        """JSON-able form (``None`` for an infinite limit)."""

        def listed(values: np.ndarray) -> list[float | None]:
            return [float(v) if np.isfinite(v) else None for v in values]

        return {
            "lower": listed(self.lower),
            "upper": listed(self.upper),
            "stiffness": self.stiffness.tolist(),
            "damping": self.damping.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> JointStops:
        """The stops written by :meth:`to_dict`."""

        def limits(values: Any, missing: float) -> np.ndarray:
            return np.array([missing if v is None else float(v) for v in values])

        return cls(
            lower=limits(data["lower"], -np.inf),
            upper=limits(data["upper"], np.inf),
            stiffness=np.asarray(data["stiffness"], dtype=float),
            damping=np.asarray(data["damping"], dtype=float),
        )

    def __repr__(self) -> str:
        return f"JointStops(n={self.n}, limited={self.limited.tolist()})"
