r"""The composite term's condition (33c) and its constant c_Γ.

With the composite term (Γ > 0), the constants of (25) in
:mod:`rled_control.analysis.conditions` are those of law (12) (:math:`\dot{\hat\theta}_J` in
:math:`\dot{\hat J}` from :math:`L_1 Y_J^T s` alone, as in the paper), and the composite part
of :math:`\dot{\hat\theta}_J`, :math:`-L_1 Y_h^T\Gamma\varepsilon` with
:math:`\varepsilon = h(q, \hat\theta_J) - h(q)`, is bounded apart (docs/DESIGN.md sections 5
and 11). It adds to T the term

.. math::

    T_\Gamma = s^T \frac{\partial\hat J}{\partial\theta_J}[L_1 Y_h^T\Gamma\varepsilon]\, M\dot q
             = \eta^T N(q)\,\dot q, \qquad \eta = \Gamma^{1/2}\varepsilon, \qquad
    N(q) = \Gamma^{1/2} Y_h(q)\, L_1\, B_s(q),

where the rows of :math:`B_s` are :math:`s^T (\partial\hat J/\partial\theta_k) M(q)` (Ĵ is
affine in θ̂_J, so N depends on q only), hence :math:`|T_\Gamma| \le c_\Gamma \|\dot q\|\|\eta\|`
with :math:`c_\Gamma = \sup_q \|N(q)\|_2` (:func:`composite_cross_gain`; for θ_J inside the box
every direction of η in the range of :math:`\Gamma^{1/2}Y_h` is reached by some θ̂_J, so this is
the supremum over θ̂_J and q̇ too; inside the box, Φ₁ = I, as for the other constants). W₁
holds :math:`\alpha T_\Gamma` beside the composite term's :math:`k_p\varepsilon^T\Gamma\varepsilon`,
and Young's inequality splits it between that and the (33) part
:math:`(\lambda_{\min}[B] - \alpha c_0)\|\dot q\|^2`; a split exists iff

.. math::

    4 k_p (\lambda_{\min}[B] - \alpha c_0) - \alpha^2 c_\Gamma^2 > 0. \qquad (33c)

(33c) is reported only when Γ > 0 (at Γ = 0, :math:`T_\Gamma \equiv 0`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rled_control.analysis.condition_values import Condition
from rled_control.controllers.desired_current.law import DesiredCurrentLaw

if TYPE_CHECKING:
    from rled_control.plant.rled_plant import RLEDPlant

__all__ = ["composite_condition", "composite_cross_gain"]


def composite_cross_gain(plant: RLEDPlant, law: DesiredCurrentLaw, q: np.ndarray) -> float:
    """‖N(q)‖₂ = ‖Γ^½ Y_h(q) L₁ B_s(q)‖₂ of (33c) (module docstring); 0 when Γ = 0.

    The rows of B_s are sᵀ (∂Ĵ/∂θ_k) M(q), s = s(e) at the true tip, so that the composite
    part of −sᵀ (dĴ/dt) M q̇ is (Γ^½ ε)ᵀ N(q) q̇ inside θ̂_J's box.

    Args:
        plant: the true plant (M and the true tip).
        law: the step-1 law (Ĵ, Y_h, Γ, L₁, s, X_d).
        q: joint positions (n,).
    """
    if not law.composite:
        return 0.0
    arm, regressor = plant.arm, law.regressor
    gains = law.gains()
    assert gains.L_1 is not None  # a composite law adapts
    s = law.saturation.s(arm.position(q) - law.target)
    mass = arm.mass_matrix(q)
    zero_speed, theta = np.zeros(arm.n), law.initial_head[law.slices.theta_J]
    unit = np.eye(regressor.l)
    # ∂Ĵ/∂θ_k = the θ-part of dĴ/dt along θ̂̇ = e_k (Ĵ is affine in θ̂_J)
    rows = np.array(
        [s @ regressor.jacobian_dot(q, zero_speed, theta, unit[k]) @ mass for k in range(len(unit))]
    )
    matrix = np.sqrt(np.asarray(gains.Gamma))[:, None] * (regressor.Y_h(q) * gains.L_1) @ rows
    return float(np.linalg.norm(matrix, 2))


def composite_condition(
    k_p: float, alpha: float, damping_min: float, c_0: float, c_Gamma: float
) -> Condition:
    """(33c): 4 k_p (λ_min[B] − α c_0) − α² c_Γ² > 0 (module docstring)."""
    return Condition(
        "33c",
        "4 k_p (λ_min[B] − α c_0) − α² c_Γ² > 0",
        4.0 * k_p * (damping_min - alpha * c_0) - alpha**2 * c_Gamma**2,
    )
