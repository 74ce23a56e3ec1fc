r"""A metric-shaped velocity reference for step 1, with a speed governor (an extension).

The transposed-Jacobian law converges at about :math:`\alpha\sigma_i(\hat J)^2` along task
direction i: the rates spread as :math:`\kappa(\hat J)^2`. This part reshapes the *direction*
of the velocity reference in y only, so that the rates are more uniform, joints deep in a
barrier zone are moved less, and the joint speed the reference asks for is bounded:

.. math::

    y &= \dot q - \phi\,\dot q_p + \alpha\,(p + p_N + p_S), \qquad
        p_S = \varrho\, d - \hat J^T s(e), \\
    \hat G(q) &= \operatorname{diag}\!\left(1 + c_g (\delta_j/\rho_j)^2\right), \qquad
        A = \hat J \hat G^{-1} \hat J^T, \\
    W &= \left((1 - \nu) I + \nu\,(A + \lambda^2 I)/c\right)^{-1}, \qquad
        d = \hat G^{-1} \hat J^T W s(e), \\
    \varrho &= \left(1 + \alpha^2 \lVert d\rVert^2 / \bar\omega^2\right)^{-1/2},

with :math:`p = \hat J^T s(e) + \nabla\mathcal B` (section 7's barrier; so
:math:`p + p_S = \varrho d + \nabla\mathcal B`), :math:`\delta_j` the depth into joint j's
barrier zone and :math:`\rho_j` its width (the law's
:class:`~rled_control.controllers.parts.limit_avoidance.LimitAvoidance`; 0 outside a zone and
:math:`\hat G = I` without a barrier), ν ∈ [0, 1] the blend toward the damped task metric,
λ ≥ 0 its damping, c > 0 a fixed scale (a constant of the law, e.g.
:math:`\sigma_{\max}(\hat J)^2` at the planned goal), :math:`c_g \ge 0` the joint-limit weight
and :math:`\bar\omega` a joint-speed bound (∞: no governor). At ν = 1 the metric is
:math:`c (A + \lambda^2 I)^{-1}`: d is c times the damped least-squares step, whose task
rates are nearly uniform. The governor keeps :math:`\alpha\lVert\varrho d\rVert <
\bar\omega`.

The force :math:`k_p p` in (9) and (13) keeps :math:`p`, so (12), (13), (27)-(28) are untouched,
and :math:`\dot I_d` needs no derivative of :math:`p_S` (it uses y, never ẏ). Off (ν = 0,
:math:`c_g = 0`, :math:`\bar\omega = \infty`, or the section absent): :math:`p_S = 0` and the
law is the paper's. ``docs/DESIGN.md`` section 13 gives the Lyapunov argument (the terms
:mod:`rled_control.analysis.lyapunov_shaping`) and what it does not prove.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.errors import InvalidParameterError

__all__ = ["VelocityShaping", "zone_depth"]


def zone_depth(barrier: LimitAvoidance | None, q: np.ndarray) -> np.ndarray | None:
    """δ_j/ρ_j, the depth into each joint's barrier zone over its width (0 outside).

    ``q`` (n,) or a batch (N, n); ``None`` without a barrier (then Ĝ = I).
    """
    if barrier is None:
        return None
    upper_edge = barrier.upper - barrier.width
    lower_edge = barrier.lower + barrier.width
    above = np.maximum(q - upper_edge, 0.0) / barrier.width
    below = np.maximum(lower_edge - q, 0.0) / barrier.width
    depth: np.ndarray = above + below
    return depth


@dataclass(frozen=True)
class VelocityShaping:
    """The metric-shaped velocity reference of the module docstring.

    Attributes:
        nu: ν ∈ [0, 1], the blend toward the damped task metric (0: none).
        damping: λ ≥ 0 of (A + λ² I); > 0 when ν = 1 (W must exist at a singularity).
        scale: c > 0, the fixed scale of A (a constant of the law).
        metric_gain: c_g ≥ 0, the joint-limit weight of Ĝ (needs the law's barrier zones).
        speed_limit: ω̄ > 0, the governor's joint-speed bound, ``inf`` for none. [rad/s]
    """

    nu: float = 0.0
    damping: float = 0.0
    scale: float = 1.0
    metric_gain: float = 0.0
    speed_limit: float = math.inf

    def __post_init__(self) -> None:
        values = {name: float(getattr(self, name)) for name in self.__dataclass_fields__}
        for name, value in values.items():
            object.__setattr__(self, name, value)
        if not (0.0 <= values["nu"] <= 1.0):
            raise InvalidParameterError("nu", values["nu"], "must be in [0, 1]")
        for name in ("damping", "metric_gain"):
            if not (math.isfinite(values[name]) and values[name] >= 0.0):
                raise InvalidParameterError(name, values[name], "must be finite and ≥ 0")
        if not (math.isfinite(values["scale"]) and values["scale"] > 0.0):
            raise InvalidParameterError("scale", values["scale"], "must be finite and > 0")
        if not values["speed_limit"] > 0.0:  # inf allowed (no governor), nan refused
            raise InvalidParameterError(
                "speed_limit", values["speed_limit"], "must be > 0 (inf: no governor)"
            )
        if values["nu"] == 1.0 and values["damping"] == 0.0:
            raise InvalidParameterError(
                "damping", 0.0, "must be > 0 when nu = 1 (W = c (A + λ²I)⁻¹ must exist)"
            )

    def shaped(
        self, J: np.ndarray, s: np.ndarray, depth: np.ndarray | None, alpha: float
    ) -> np.ndarray:
        r"""p_S = ϱ d − Ĵᵀ s(e) at one sample (J (m, n), s (m,)) or a batch (J (N, m, n)).

        Args:
            J: Ĵ(q, θ̂_J).
            s: s(e).
            depth: δ/ρ (n,) or (N, n) (:func:`zone_depth`), or ``None`` (Ĝ = I).
            alpha: α of (10)-(11).
        """
        batch = J.ndim == 3
        m = J.shape[-2]
        JTs = np.einsum("...mn,...m->...n", J, s)
        inverse_metric = (
            np.ones(JTs.shape) if depth is None else 1.0 / (1.0 + self.metric_gain * depth**2)
        )
        # (1 − ν) I + ν (Ĵ Ĝ⁻¹ Ĵᵀ + λ² I)/c, solved against s: W s
        A = np.einsum("...mn,...n,...pn->...mp", J, inverse_metric, J)
        eye = np.eye(m)
        blended = (1.0 - self.nu) * eye + self.nu * (A + self.damping**2 * eye) / self.scale
        Ws = (
            np.linalg.solve(blended, s[..., None])[..., 0] if batch else np.linalg.solve(blended, s)
        )
        d = inverse_metric * np.einsum("...mn,...m->...n", J, Ws)
        if math.isinf(self.speed_limit):
            return np.asarray(d - JTs)
        norm2 = np.sum(d * d, axis=-1, keepdims=True)
        governor = 1.0 / np.sqrt(1.0 + alpha * alpha * norm2 / self.speed_limit**2)
        return np.asarray(governor * d - JTs)

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers (the scenario's ``velocity_shaping``; ``None`` for ω̄ = ∞)."""
        return {
            "nu": self.nu,
            "damping": self.damping,
            "scale": self.scale,
            "metric_gain": self.metric_gain,
            "speed_limit": None if math.isinf(self.speed_limit) else self.speed_limit,
        }
