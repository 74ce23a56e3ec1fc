r"""The Lyapunov terms the metric-shaped velocity reference adds (docs/DESIGN.md section 13).

With a velocity shaping
(:class:`~rled_control.controllers.parts.velocity_shaping.VelocityShaping`) y gains
:math:`\delta_S = \alpha p_S`, :math:`p_S = \varrho d - \hat J^T s(e)`, beside section 12's
offsets: :math:`y = y_0 + \delta_{ff} + \delta_N + \delta_S`, :math:`y_0 = \dot q + \alpha p`.
It enters exactly as :math:`\delta_N` does (:mod:`rled_control.analysis.lyapunov_path`):
V₁'s kinetic and cross terms produce :math:`y_0`, the z, v terms and (40) see the law's y, so
besides the terms of :mod:`~rled_control.analysis.lyapunov` and the path's:

* ``shaping`` (:math:`\dot V_1`, :math:`\dot V_2`): with the paper's weights (13)
  :math:`P_S = \delta_S^T K_N\hat K_N^{-1}(K_v v + K_I z)`; with the complete law (13c)
  :math:`\delta_S^T(K_v v + K_I (z - z^*)) + \Delta\theta_K^T \hat K_N^{-1}
  \operatorname{diag}(\delta_S)\, w`;
* ``shaping_current`` (:math:`\dot V_2` only): :math:`-\delta_S^T K_N \tilde I`.

:func:`shaping_offset` computes :math:`\delta_S` from the equations (W inverted, Ĝ from the
barrier's zones), not from the law's code, so the identity also holds the law to them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rled_control.analysis.lyapunov import LyapunovModel
    from rled_control.controllers.spid import SPIDController

__all__ = ["SHAPING_TERMS", "shaping_offset", "shaping_terms"]

Array = np.ndarray

#: The named terms of a velocity shaping (V̇₁ has the first, V̇₂ both).
SHAPING_TERMS = ("shaping", "shaping_current")


def shaping_offset(controller: SPIDController, q: Array, s: Array, J_hat: Array) -> Array | None:
    """δ_S = α (ϱ d − Ĵᵀ s(e)) at one state; ``None`` without a shaping."""
    law = controller.desired_current_law
    shaping = law.velocity_shaping
    if shaping is None:
        return None
    alpha = float(controller.gains.alpha)
    n, m = J_hat.shape[1], J_hat.shape[0]
    G = np.ones(n)
    barrier = law.limit_avoidance
    if barrier is not None:
        upper, lower = barrier.upper - barrier.width, barrier.lower + barrier.width
        depth = (np.maximum(q - upper, 0.0) + np.maximum(lower - q, 0.0)) / barrier.width
        G = 1.0 + shaping.metric_gain * depth**2
    G_inv = np.diag(1.0 / G)
    A = J_hat @ G_inv @ J_hat.T
    W = np.linalg.inv(
        (1.0 - shaping.nu) * np.eye(m)
        + shaping.nu * (A + shaping.damping**2 * np.eye(m)) / shaping.scale
    )
    d = G_inv @ J_hat.T @ W @ s
    governor = (1.0 + alpha**2 * float(d @ d) / shaping.speed_limit**2) ** -0.5
    offset: Array = alpha * (governor * d - J_hat.T @ s)
    return offset


def shaping_terms(
    model: LyapunovModel,
    part: Mapping[str, object],
    delta: Array,
    *,
    I_tilde: Array,  # noqa: N803 (paper symbol)
) -> tuple[float, float]:
    """(``shaping``, ``shaping_current``) of the module docstring at one state.

    Args:
        model: what V and W read (:class:`~rled_control.analysis.lyapunov.LyapunovModel`).
        part: the common quantities at the state (p, v, z, θ̂_K).
        delta: δ_S of :func:`shaping_offset`.
        I_tilde: I − I_d (n,).
    """
    k_p = float(model.controller.gains.k_p)
    p, v, z, theta_K = (np.asarray(part[name], dtype=float) for name in ("p", "v", "z", "theta_K"))
    K_N = model.plant.actuators.torque_constant
    K_v, K_I = model.gains["K_v"], model.gains["K_I"]
    z_centred = z if model.rest_z is None else z - model.rest_z
    if model.complete:  # constant weights; (13c)'s rate has the law's y
        w = k_p * p + K_v * v + K_I * z
        through_y = float(delta @ (K_v * v + K_I * z_centred)) + float(
            np.sum((K_N - theta_K) * delta * w / theta_K)
        )
    else:
        through_y = float(delta @ (K_N / theta_K * (K_v * v + K_I * z_centred)))
    return through_y, -float(delta @ (K_N * I_tilde))
