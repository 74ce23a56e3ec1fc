"""The values of the paper's step 1: its gains, its outputs, its state layout, its estimates.

:class:`DesiredCurrentGains` (the gains of (9)-(13)), :class:`DesiredCurrent` and
:class:`DesiredCurrentBatch` (one evaluation, a batch), :class:`StepOneSlices` (where step
1's blocks lie in a controller's state) and :func:`step_one_estimate_info` (θ̂_J and θ̂_K as
the record describes them). The law itself is
:class:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from rled_control.controllers.base import EstimateInfo
from rled_control.controllers.parts.parameters import (
    diagonal_gain,
    jsonable,
    scalar_gain,
)
from rled_control.controllers.protocols import (
    ProjectionBounds,
)

__all__ = [
    "DesiredCurrent",
    "DesiredCurrentBatch",
    "DesiredCurrentGains",
    "StepOneSlices",
    "TORQUE_ADAPTATIONS",
    "step_one_estimate_info",
]


#: The laws of θ̂_K: ``"paper"``, (13); ``"complete"``, (13c) of DESIGN.md section 11,
#: θ̂̇_K = Φ₂ L₂ᶜ diag(y) I_d with L₂ᶜ = L₂ θ̂_K(0)/k_p, whose argument has no item-1 term.
TORQUE_ADAPTATIONS = ("paper", "complete")


@dataclass(frozen=True, eq=False)
class DesiredCurrentGains:
    """The gains of step 1, (9)-(13) (all diagonal), for the controllers that use it alone.

    Every gain except ``k_p`` and ``alpha`` is a positive diagonal matrix given as a scalar,
    its diagonal or a diagonal matrix (read-only arrays after construction; 0-d for a
    scalar). ``L_1`` and ``L_2`` may be ``None`` for a law without adaptation.

    Attributes:
        k_p: proportional gain, K_p = k_p I (eq. 9).
        K_v: gain on the filtered velocity v (eq. 9), (n,).
        K_I: integral gain (eq. 9), (n,); zero only with ``allow_zero_integral``.
        Lambda: filter pole Λ of v (eq. 10), (n,). [1/s]
        alpha: the positive constant α of eqs. (10)-(11).
        L_1: kinematic adaptation gain (eq. 12), (l,), or ``None`` (no adaptation).
        L_2: torque-constant adaptation gain (eq. 13), (n,), or ``None`` (no adaptation).
        allow_zero_integral: permit K_I = 0 (integrator off).
        Gamma: Γ ⪰ 0 of the composite kinematic term, one entry per task axis (m,) or a
            scalar; default 0, the paper's law (12) (an extension; read only with L_1).

    Raises:
        InvalidParameterError: a gain is not positive, finite, scalar/1-D or diagonal (the
            message names the gain).
    """

    k_p: float
    K_v: np.ndarray
    K_I: np.ndarray
    Lambda: np.ndarray
    alpha: float
    L_1: np.ndarray | None = None
    L_2: np.ndarray | None = None
    allow_zero_integral: bool = False
    Gamma: np.ndarray = field(default_factory=lambda: np.array(0.0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_p", scalar_gain("k_p", self.k_p))
        object.__setattr__(self, "alpha", scalar_gain("alpha", self.alpha))
        for name in ("K_v", "K_I", "Lambda", "L_1", "L_2", "Gamma"):
            value = getattr(self, name)
            if value is None and name in ("L_1", "L_2"):
                continue
            allow_zero = name == "Gamma" or (name == "K_I" and bool(self.allow_zero_integral))
            object.__setattr__(self, name, diagonal_gain(name, value, allow_zero))

    @property
    def adaptive(self) -> bool:
        """Whether both adaptation gains are given."""
        return self.L_1 is not None and self.L_2 is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary of the gains (``L_1``, ``L_2`` only when given)."""
        return {
            f.name: jsonable(getattr(self, f.name))
            for f in fields(self)
            if getattr(self, f.name) is not None
        }


class DesiredCurrent(NamedTuple):
    """One evaluation of step 1 (its state rates are in the caller's derivative buffer).

    Attributes:
        desired_current: I_d of eq. (9) (n,). [A]
        desired_current_rate: İ_d (n,) (module docstring), or ``None`` when not asked for.
            [A/s]
        y: the signal y of eq. (11) (n,), a view of the derivative buffer (ż = y).
        error: e = X − X_d (m,). [m]
    """

    desired_current: np.ndarray
    desired_current_rate: np.ndarray | None
    y: np.ndarray
    error: np.ndarray


class DesiredCurrentBatch(NamedTuple):
    """Step 1 on a batch of N samples (each field gains a leading batch axis).

    Attributes:
        error: e (N, m). [m]
        desired_current: I_d (N, n). [A]
        desired_current_rate: İ_d (N, n), or ``None`` when not asked for. [A/s]
        y: y of (11) (N, n).
        v_dot: v̇ of (10) (N, n).
        theta_J_dot: θ̂̇_J of (12), (14) (N, l). [m/s]
        theta_K_dot: θ̂̇_K of (13), (15) (N, n). [N·m/(A·s)]
    """

    error: np.ndarray
    desired_current: np.ndarray
    desired_current_rate: np.ndarray | None
    y: np.ndarray
    v_dot: np.ndarray
    theta_J_dot: np.ndarray
    theta_K_dot: np.ndarray


@dataclass(frozen=True)
class StepOneSlices:
    """Where step 1's blocks lie at the head of the controller state.

    The head is ``[v (n), z (n), θ̂_J (l), θ̂_K (n)]``, and with a reference path
    (:class:`~rled_control.controllers.parts.reference_path.ReferencePath`) the controller's
    clock τ (1) last: ``[v, z, θ̂_J, θ̂_K, τ]``, τ(0) = 0, τ̇ = 1 (the compiled kernel reads
    this layout).

    Attributes:
        v: filtered velocity of (10).
        z: integral of (9).
        theta_J: kinematic estimate θ̂_J.
        theta_K: diagonal of K̂_N.
        size: the length of the head: 3n + l, or 3n + l + 1 with the clock.
        tau: the clock τ (one entry), or ``None`` without a reference path.
    """

    v: slice
    z: slice
    theta_J: slice
    theta_K: slice
    size: int
    tau: slice | None = None


def step_one_estimate_info(
    n: int,
    l: int,  # noqa: E741
    bounds: ProjectionBounds,
    *,
    adaptive: bool = True,
) -> tuple[EstimateInfo, EstimateInfo]:
    """θ̂_J and θ̂_K as the record describes them (adapted by (12)-(13), or frozen).

    Args:
        n: number of joints.
        l: number of kinematic parameters.
        bounds: the projection bounds (14)-(15).
        adaptive: whether (12)-(13) adapt them; otherwise they keep their initial values,
            no equation is named and no bounds are described (nothing projects them).
    """
    kinematic = EstimateInfo(
        "theta_J",
        r"\hat\theta_J",
        "kinematic parameters" if adaptive else "kinematic parameters (frozen)",
        "m",
        "kinematic_parameter",
        l,
        lower=tuple(bounds.theta_J_min.tolist()) if adaptive else None,
        upper=tuple(bounds.theta_J_max.tolist()) if adaptive else None,
        truth="kinematic_parameters",
        equation="12" if adaptive else "",
    )
    torque = EstimateInfo(
        "theta_K",
        r"\hat\theta_K",
        "diagonal of K̂_N in I_d" if adaptive else "diagonal of K̂_N in I_d (frozen)",
        "N·m/A",
        "joint",
        n,
        lower=(bounds.theta_K_min,) * n if adaptive else None,
        upper=(math.inf,) * n if adaptive else None,
        positive=True,
        truth="torque_constant",
        equation="13" if adaptive else "",
    )
    return kinematic, torque
