r"""The composite kinematic term's gain Γ for any arm (:func:`composite_gain`).

**Composite kinematic term** (an extension of the paper's law, :func:`composite_gain`; on in
:func:`~rled_control.design.spid_rules.default_gains` unless ``composite=False``, which keeps
law (12)). At rest the believed-tip error obeys
:math:`\dot\varepsilon = -Y_h L_1 Y_h^T \Gamma \varepsilon` (DESIGN.md section 5):
with a scalar Γ its rates lie between
:math:`L_1 \Gamma \lambda_{\min}(Y_h Y_h^T)` and :math:`L_1 \Gamma \lambda_{\max}(Y_h Y_h^T)`.
The rule sets the *fastest* identification rate anywhere,
:math:`\kappa = \bar L_1 \Gamma \bar\sigma_h^2` with
:math:`\bar\sigma_h^2 = \max_{\mathcal Q \cup \{q_0\}} \lambda_{\max}(Y_h Y_h^T)`, to a multiple
of the slow closed-loop rate :math:`r = \min_j K_{I,j}\Lambda_j / K_{v,j} = \min_j K_{I,j}/D_j`
(the integral rate above: 1.5 1/s by these rules, more where the gravity stiffness sets K_I;
3.1 1/s for the paper's gains):

.. math:: \Gamma = \frac{c_\Gamma\, r}{\bar L_1 \bar\sigma_h^2}, \qquad
    c_\Gamma = \text{COMPOSITE\_RATE\_RATIO} = 10.

Slower (:math:`c_\Gamma \le 1`) leaves the believed tip millimetres to centimetres off at the
end of a 10 s run; faster buys little in the well-observed directions (the slow ones are set
by :math:`\lambda_{\min}/\lambda_{\max}` of the posture: 0.015 for a Panda at its target, 2e-4
for a generated prismatic chain) and the forward-Euler update needs :math:`h\kappa < 2` (at
1 kHz, :math:`\kappa = 15`-30 1/s is far from it). :math:`c_\Gamma` was chosen under the
earlier gain rules on 7 arms (paper, ur3, ur10, panda, xarm7, z1, kinova). Re-checked under
these rules (``benchmarks/bench_composite.py --part rule``: the builder's scenarios with and
without the term, ±20 % kinematic and ±30 % actuator errors, seeds 0-2, the builder's horizon,
continuous time) on those 7 arms, on 4 held out then (UR5, the builder tests' 4-DOF chain, a
5-joint chain with rotated origins, a 6-joint chain with a prismatic joint) and on 4 nobody had
looked at (so101, finger_edu, baxter, asr_twodof; the double pendulum has no target 0.3-0.45 m
from its start), 45 runs: every one of the 40 runs that settles with Γ = 0 settles with the
rule (settling time changed by −26.5 to +0.56 s; the −26.5 s is the prismatic chain, 53.9 →
27.4 s), the final ‖e‖ is below 0.04 mm either way but for the prismatic chain (0.63 → 0.03
mm), and the final ‖ε‖ goes from 11-200 mm to at most 2.4 mm (below 0.01 mm on 28 of the 40;
the slow directions of the Panda, z1 and the generated chains leave 0.1-2.4 mm). Of the 5 runs
that do not settle within the horizon with Γ = 0, the prismatic chain's two settle with the
rule (31.5 s and 25.1 s) and finger_edu's three do not settle either way (final ‖e‖ 7.5-9.8 mm,
changed by −19 % to +11 %; ‖ε‖ below 0.0001 mm). With a camera, the rule needs the camera's
forward prediction (with a held frame the motion :math:`J\dot q\tau` looks like a kinematic
error; see :mod:`rled_control.plant.camera` for where the loop breaks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.controllers.spid.law import SPIDGains
from rled_control.design.workspace import workspace_sample
from rled_control.errors import InvalidParameterError

__all__ = ["COMPOSITE_RATE_RATIO", "CompositeGain", "PositionRegressorLike", "composite_gain"]

#: Fastest identification rate of the composite term, per unit of the slow rate r [-].
COMPOSITE_RATE_RATIO = 10.0


class PositionRegressorLike(Protocol):
    """What :func:`composite_gain` needs of a kinematic regressor."""

    def Y_h(self, q: np.ndarray) -> np.ndarray:  # noqa: N802 (the paper's symbol)
        """The position regressor ∂h/∂θ at q (m, l)."""


@dataclass(frozen=True)
class CompositeGain:
    """The composite kinematic gain Γ of :func:`composite_gain`, with what the rule used.

    Attributes:
        Gamma: Γ, the same on every task axis [1/s per unit of L₁].
        integral_rate: r = min_j K_I,j Λ_j / K_v,j, the slow closed-loop rate [1/s].
        position_sigma_squared: σ̄_h² = max λ_max(Y_h Y_hᵀ) over the sample and q0 [-].
        identification_rate: κ = max L₁ · Γ · σ̄_h², the fastest identification rate [1/s].
    """

    Gamma: float
    integral_rate: float
    position_sigma_squared: float
    identification_rate: float


def composite_gain(
    arm: ArmModel,
    regressor: PositionRegressorLike,
    gains: SPIDGains,
    *,
    start: np.ndarray | None = None,
    rate_ratio: float = COMPOSITE_RATE_RATIO,
    seed: int = 0,
) -> CompositeGain:
    """Γ of the composite kinematic term by the rule of the module docstring.

    Args:
        arm: the nominal arm (its joint limits bound the workspace sample).
        regressor: its kinematic regressor (the nominal structure: Y_h only).
        gains: the other gains (K_I, Λ, K_v give the slow rate r; L₁ the adaptation gain).
        start: the start configuration q0 (n,), added to the sample.
        rate_ratio: c_Γ, the fastest identification rate per unit of r.
        seed: seed of the workspace sample.

    Raises:
        InvalidParameterError: a rate ratio that is not positive and finite.
    """
    if not (np.isfinite(rate_ratio) and rate_ratio > 0.0):
        raise InvalidParameterError("rate_ratio", rate_ratio, "must be positive and finite")
    sample = workspace_sample(arm, seed=seed)
    if start is not None:
        sample = np.vstack((sample, np.asarray(start, dtype=float)[None, :]))
    sigma_squared = 0.0
    for q in sample:
        position_regressor = regressor.Y_h(q)
        sigma_squared = max(
            sigma_squared,
            float(np.linalg.eigvalsh(position_regressor @ position_regressor.T).max()),
        )
    integral_rate = float(np.min(gains.K_I * gains.Lambda / gains.K_v))
    adaptation = float(np.max(gains.L_1))
    gamma = rate_ratio * integral_rate / (adaptation * sigma_squared)
    return CompositeGain(
        Gamma=gamma,
        integral_rate=integral_rate,
        position_sigma_squared=sigma_squared,
        identification_rate=adaptation * gamma * sigma_squared,
    )
