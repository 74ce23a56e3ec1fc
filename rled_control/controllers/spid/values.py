"""The SP-ID law's values: its gains, its initial estimates and its projection bounds.

:class:`SPIDGains` declares the gain list once: each field's metadata (:class:`GainSpec`: what
it has one entry per, whether it may be zero, the equation it enters) drives its check here,
the sizing of the scenario's ``gains`` section
(:mod:`rled_control.controllers.spid.config`) and :data:`SPID_GAINS`, the list a reader of
the law (the tests, the kernel's packer) iterates over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from rled_control.controllers.parts.parameters import diagonal_gain as _gain
from rled_control.controllers.parts.parameters import jsonable as _jsonable
from rled_control.controllers.parts.parameters import scalar_gain as _scalar_gain
from rled_control.controllers.parts.parameters import vector as _vector
from rled_control.errors import InvalidParameterError, OutsideBoundsError

__all__ = [
    "SPID_GAINS",
    "GainSpec",
    "SPIDBounds",
    "SPIDEstimates",
    "SPIDGains",
]

#: What a gain has one value per: a scalar of the law, a joint, a kinematic parameter of θ_J,
#: a task axis, or a flag (not a gain value).
GainEntries = Literal["scalar", "joint", "parameter", "task_axis", "flag"]


@dataclass(frozen=True)
class GainSpec:
    """One field of :class:`SPIDGains`, as its metadata declares it.

    Attributes:
        name: the field's name (the YAML key of ``controller.gains``).
        entries: what it has one value per (:data:`GainEntries`).
        zero: when an entry may be 0: ``"never"`` (> 0), ``"always"`` (≥ 0, e.g. Γ), or
            ``"allow_zero_integral"`` (K_I: only with that flag).
        equation: the paper's equation it enters (``""`` for a flag).
        step: 1 for the desired current (9)-(15), 2 for the voltage (36)-(40).
    """

    name: str
    entries: GainEntries
    zero: Literal["never", "always", "allow_zero_integral"] = "never"
    equation: str = ""
    step: Literal[1, 2] = 1


def _spec(entries: GainEntries, equation: str, step: Literal[1, 2] = 1, **more: Any) -> Any:
    """The dataclass field metadata of one gain (read back by :func:`gain_specs`)."""
    return {"gain": {"entries": entries, "equation": equation, "step": step, **more}}


@dataclass(frozen=True, eq=False)
class SPIDGains:
    """Feedback and adaptation gains of the SP-ID law (all diagonal, paper Section III).

    Every gain except ``k_p``, ``alpha`` and ``Gamma`` is a positive diagonal matrix, given as
    a scalar (times the identity), its diagonal, or a diagonal matrix; after construction it
    is a read-only array (0-d for a scalar). ``Gamma`` is the same but ⪰ 0 (entries ≥ 0).
    Sizes are checked by :class:`SPIDController`.

    Attributes:
        k_p: proportional gain, K_p = k_p I (eq. 9).
        K_v: gain on the filtered velocity v (eq. 9), (n,).
        K_I: integral gain (eq. 9), (n,); zero only with ``allow_zero_integral``.
        Lambda: filter pole Λ of v (eq. 10), (n,). [1/s]
        alpha: the positive constant α of eqs. (10)-(11).
        K_D: current-error gain (eq. 36), (n,). [V/A]
        L_1: kinematic adaptation gain (eq. 12), (l,).
        L_2: torque-constant adaptation gain in I_d (eq. 13), (n,).
        L_L: inductance adaptation gain (eq. 37), (n,).
        L_R: resistance adaptation gain (eq. 38), (n,).
        L_E: back-EMF adaptation gain (eq. 39), (n,).
        L_N: K'_N adaptation gain (eq. 40), (n,).
        allow_zero_integral: permit K_I = 0 (integrator off; e.g. to show the gravity offset
            the integrator removes).
        Gamma: weight Γ ⪰ 0 of the composite term of the kinematic law,
            −L₁ Y_hᵀ(q) Γ (h(q, θ̂_J) − X), one entry per task axis (m,) [1/s per m² of
            L₁]; default 0, the paper's law (12) exactly (the term is then skipped).

    Raises:
        InvalidParameterError: a gain is not positive, finite, scalar/1-D or diagonal (the
            message names the gain).
    """

    k_p: float = field(metadata=_spec("scalar", "9"))
    K_v: np.ndarray = field(metadata=_spec("joint", "9"))
    K_I: np.ndarray = field(metadata=_spec("joint", "9", zero="allow_zero_integral"))
    Lambda: np.ndarray = field(metadata=_spec("joint", "10"))
    alpha: float = field(metadata=_spec("scalar", "10"))
    K_D: np.ndarray = field(metadata=_spec("joint", "36", 2))
    L_1: np.ndarray = field(metadata=_spec("parameter", "12"))
    L_2: np.ndarray = field(metadata=_spec("joint", "13"))
    L_L: np.ndarray = field(metadata=_spec("joint", "37", 2))
    L_R: np.ndarray = field(metadata=_spec("joint", "38", 2))
    L_E: np.ndarray = field(metadata=_spec("joint", "39", 2))
    L_N: np.ndarray = field(metadata=_spec("joint", "40", 2))
    allow_zero_integral: bool = field(default=False, metadata=_spec("flag", ""))
    Gamma: np.ndarray = field(
        default_factory=lambda: np.array(0.0),
        metadata=_spec("task_axis", "12", zero="always"),
    )

    def __post_init__(self) -> None:
        for spec in gain_specs():
            value = getattr(self, spec.name)
            if spec.entries == "scalar":
                object.__setattr__(self, spec.name, _scalar_gain(spec.name, value))
            elif spec.entries != "flag":
                allow_zero = spec.zero == "always" or (
                    spec.zero == "allow_zero_integral" and bool(self.allow_zero_integral)
                )
                object.__setattr__(self, spec.name, _gain(spec.name, value, allow_zero))

    @property
    def composite(self) -> bool:
        """Whether the composite kinematic term is on (some Γ entry > 0)."""
        return bool(np.any(self.Gamma > 0.0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary of the gains."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self)}


def gain_specs() -> tuple[GainSpec, ...]:
    """Every field of :class:`SPIDGains` with its declared metadata, in the field order."""
    return tuple(GainSpec(f.name, **f.metadata["gain"]) for f in fields(SPIDGains))


@dataclass(frozen=True, eq=False)
class SPIDEstimates:
    """Initial estimates of the uncertain parameters (the adaptive states at t = 0).

    The field names are the state's (:class:`SPIDState`) and the record's: one spelling per
    estimate (the scenario YAML's ``K_N_hat``, ``L_hat``, ... map onto them).

    Attributes:
        theta_J: kinematic parameters θ̂_J (l,) in the regressor's order. [m]
        theta_K: diagonal of K̂_N used in I_d (eq. 9), > 0, (n,). [N·m/A]
        theta_L: diagonal of L̂ (eq. 36), > 0, (n,). [H]
        theta_R: diagonal of R̂, > 0, (n,). [Ω]
        theta_KE: diagonal of K̂_E, > 0, (n,). [V·s/rad]
        theta_KN_prime: diagonal of K̂'_N used in u (eq. 36), > 0, (n,). [N·m/A]

    The n-sized fields may be scalars (broadcast by the controller).

    Raises:
        InvalidParameterError: a value is not finite, not 1-D, or (actuator estimates) not
            positive.
    """

    theta_J: np.ndarray
    theta_K: np.ndarray
    theta_L: np.ndarray
    theta_R: np.ndarray
    theta_KE: np.ndarray
    theta_KN_prime: np.ndarray

    def __post_init__(self) -> None:
        theta_J = _vector("theta_J", self.theta_J)
        if theta_J.ndim != 1:
            raise InvalidParameterError("theta_J", self.theta_J, "must be a 1-D sequence (l,)")
        object.__setattr__(self, "theta_J", theta_J)
        for name in ("theta_K", "theta_L", "theta_R", "theta_KE", "theta_KN_prime"):
            value = _vector(name, getattr(self, name))
            if not np.all(value > 0.0):
                raise InvalidParameterError(
                    name, getattr(self, name), "every entry must be positive (> 0)"
                )
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary of the estimates."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, eq=False)
class SPIDBounds:
    """Projection bounds: θ̂_J ∈ [theta_J_min, theta_J_max] (eq. 14), θ̂_K ≥ theta_K_min (15).

    Attributes:
        theta_J_min: lower bounds (l,) (``-inf`` allowed). [m]
        theta_J_max: upper bounds (l,) (``+inf`` allowed), > theta_J_min. [m]
        theta_K_min: lower bound of every θ̂_K entry, > 0 so that K̂_N stays invertible.

    Raises:
        InvalidParameterError: NaN, mismatched lengths, min ≥ max, or theta_K_min ≤ 0.
    """

    theta_J_min: np.ndarray
    theta_J_max: np.ndarray
    theta_K_min: float = 1e-3  # [N·m/A]

    def __post_init__(self) -> None:
        lower = _vector("theta_J_min", self.theta_J_min, finite=False)
        upper = _vector("theta_J_max", self.theta_J_max, finite=False)
        if lower.ndim != 1 or upper.ndim != 1 or lower.shape != upper.shape:
            raise InvalidParameterError(
                "theta_J_min/theta_J_max",
                (self.theta_J_min, self.theta_J_max),
                "must be 1-D sequences of the same length (l,)",
            )
        if not np.all(lower < upper):
            index = int(np.flatnonzero(~(lower < upper))[0])
            raise OutsideBoundsError(
                "theta_J_min/theta_J_max",
                (lower.tolist(), upper.tolist()),
                "every lower bound must be < its upper bound",
                index=index,
                entry=None,
                entry_value=float(lower[index]),
                bound_name="theta_J_max",
                bound=float(upper[index]),
            )
        theta_K_min = float(self.theta_K_min)
        if not (math.isfinite(theta_K_min) and theta_K_min > 0.0):
            raise InvalidParameterError("theta_K_min", self.theta_K_min, "must be > 0, finite")
        object.__setattr__(self, "theta_J_min", lower)
        object.__setattr__(self, "theta_J_max", upper)
        object.__setattr__(self, "theta_K_min", theta_K_min)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary (``±inf`` become ``±Infinity`` floats)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self)}


#: The gains of the SP-ID law, declared once by :class:`SPIDGains`'s fields.
SPID_GAINS: tuple[GainSpec, ...] = gain_specs()
