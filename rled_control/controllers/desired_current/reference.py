r"""The paper's step 1, (9)-(15), written once plainly at one sample: the oracle of the law.

:class:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw` evaluates step 1
twice, optimised for one sample (its ``evaluate``, the hot path) and vectorised over a batch
(its ``evaluate_many``); the compiled kernel has a third form.
:func:`desired_current_reference` is the same law as the equations read, one line each, for
the tests to hold the other forms against. It reads only
the law's public description (gains, bounds, target, saturation, barrier, regressor) and
shares none of its code beyond the saturation, the barrier and the regressor functions.

With :math:`e = X - X_d`, :math:`p = \hat J^T(q) s(e) + \nabla\mathcal B(q)` (the barrier an
extension, 0 without one), :math:`\hat\theta_J` and :math:`\hat\theta_K` the state's
estimates projected onto their bounds:

.. math::

    y &= \dot q + \alpha p \qquad (11) \\
    \dot v &= -\Lambda v + y \qquad (10), \qquad \dot z = y \\
    I_d &= -\hat K_N^{-1}(k_p p + K_v v + K_I z) \qquad (9) \\
    \dot{\hat\theta}_J &= \Phi_1\!\left(L_1 [Y_J^T(q,\dot q) s(e) - Y_h^T(q)\Gamma
        (h(q,\hat\theta_J) - X)]\right) \qquad (12), (14) \\
    \dot{\hat\theta}_K &= \Phi_2\!\left(-L_2 \operatorname{diag}(\dot q)\, p\right)
        \qquad (13), (15)

(with a velocity shaping, an extension, y gains :math:`\alpha p_S` of
:mod:`rled_control.controllers.parts.velocity_shaping`, written here with W inverted) and
:math:`\dot I_d` by the product rule on (9), with :math:`\hat{\dot e} = \hat J\dot q`
(the law's one approximation) and :math:`\dot p = \dot{\hat J}^T s + \hat J^T (s'(e) \odot
\hat{\dot e}) + \operatorname{diag}(\nabla^2\mathcal B)\dot q`:

.. math::

    \dot I_d = -\hat K_N^{-1}(k_p \dot p + K_v \dot v + K_I y)
        + \hat K_N^{-2} (k_p p + K_v v + K_I z) \dot{\hat\theta}_K .
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rled_control.controllers.desired_current.law import DesiredCurrentLaw

__all__ = ["StepOneReference", "desired_current_reference"]


class StepOneReference(NamedTuple):
    """Step 1 at one sample, every quantity by its equation.

    Attributes:
        error: e = X − X_d (m,). [m]
        desired_current: I_d of (9) (n,). [A]
        desired_current_rate: İ_d (n,). [A/s]
        y: y of (11) (n,), also ż.
        v_dot: v̇ of (10) (n,).
        theta_J_dot: θ̂̇_J of (12), (14) (l,); zeros without adaptation. [m/s]
        theta_K_dot: θ̂̇_K of (13), (15) (n,); zeros without adaptation.
    """

    error: np.ndarray
    desired_current: np.ndarray
    desired_current_rate: np.ndarray
    y: np.ndarray
    v_dot: np.ndarray
    theta_J_dot: np.ndarray
    theta_K_dot: np.ndarray


def desired_current_reference(
    law: DesiredCurrentLaw,
    X: np.ndarray,  # noqa: N803 (paper symbol)
    q: np.ndarray,
    qd: np.ndarray,
    v: np.ndarray,
    z: np.ndarray,
    theta_J: np.ndarray,  # noqa: N803
    theta_K: np.ndarray,  # noqa: N803
    tau: float | None = None,
) -> StepOneReference:
    """Step 1, (9)-(15), of ``law`` at one sample (module docstring).

    Args:
        law: the law whose gains, bounds, target, saturation and barrier are used.
        X: task position (m,). [m]
        q: joint positions (n,).
        qd: joint velocities (n,).
        v: filter state (n,).
        z: integral (n,).
        theta_J: θ̂_J (l,) as the integrator holds it (projected here). [m]
        theta_K: θ̂_K (n,) as the integrator holds it (projected here). [N·m/A]
        tau: the controller's clock τ, needed when the law has a reference path
            (:class:`~rled_control.controllers.parts.reference_path.ReferencePath`: the moving
            set-point X_r(τ), its feed-forward and the null-space term); ignored otherwise.

    Returns:
        The :class:`StepOneReference`.
    """
    regressor, gains, bounds = law.regressor, law.gains(), law.bounds
    n, l = len(q), len(theta_J)  # noqa: E741 (the paper's symbol)
    k_p, alpha = float(gains.k_p), float(gains.alpha)
    K_v, K_I, Lambda = (np.broadcast_to(g, (n,)) for g in (gains.K_v, gains.K_I, gains.Lambda))

    # the estimates the law uses: the integrator's, projected onto the bounds
    theta_J = np.clip(theta_J, bounds.theta_J_min, bounds.theta_J_max)
    theta_K = np.maximum(theta_K, bounds.theta_K_min)

    path = law.reference_path
    X_r, X_r_dot = law.target, np.zeros_like(law.target)  # the paper: X_d, constant
    q_p, q_p_dot, c = np.zeros(n), np.zeros(n), 0.0
    if path is not None:  # the moving set-point (reference_path.py)
        if tau is None:
            raise ValueError("a law with a reference path needs the clock tau")
        q_p, q_p_dot = path.trajectory.evaluate(tau)
        q_end, _ = path.trajectory.evaluate(path.end_time)
        X_r = law.target + (
            regressor.position(q_p, path.theta_J) - regressor.position(q_end, path.theta_J)
        )
        X_r_dot = regressor.jacobian(q_p, path.theta_J) @ q_p_dot
        c = 1.0 if tau < path.end_time else 0.0
    e = X - X_r
    s = law.saturation.s(e)
    s_prime = law.saturation.s_prime(e)
    J_hat = regressor.jacobian(q, theta_J)  # Ĵ(q, θ̂_J) (m, n)
    p = J_hat.T @ s
    barrier_rate = np.zeros(n)  # d/dt ∇𝓑(q) = diag ∇²𝓑(q) q̇
    barrier = law.limit_avoidance
    if barrier is not None:  # ∇𝓑 = 0 outside the zones
        terms = barrier.terms(q)
        p = p + terms.gradient
        barrier_rate = terms.curvature * qd

    y = qd + alpha * p  # (11)
    if path is not None:
        if path.feed_forward:
            y = y - q_p_dot
        if path.null_space_gain > 0.0 and n > len(X) and c > 0.0:
            # exact projector onto the null space of Ĵ: I − Ĵᵀ(ĴĴᵀ)⁻¹Ĵ
            projector = np.eye(n) - J_hat.T @ np.linalg.solve(J_hat @ J_hat.T, J_hat)
            y = y + alpha * path.null_space_gain * c * (projector @ (q - q_p))
    shaping = law.velocity_shaping
    if shaping is not None:  # + α p_S, p_S = ϱ d − Ĵᵀ s (velocity_shaping.py)
        G = np.ones(n)  # the diagonal of Ĝ(q): 1 + c_g (δ_j/ρ_j)² in a barrier zone
        if barrier is not None:
            upper, lower = barrier.upper - barrier.width, barrier.lower + barrier.width
            depth = (np.maximum(q - upper, 0.0) + np.maximum(lower - q, 0.0)) / barrier.width
            G = 1.0 + shaping.metric_gain * depth**2
        G_inv = np.diag(1.0 / G)
        A = J_hat @ G_inv @ J_hat.T
        m = len(s)
        W = np.linalg.inv(
            (1.0 - shaping.nu) * np.eye(m)
            + shaping.nu * (A + shaping.damping**2 * np.eye(m)) / shaping.scale
        )
        d = G_inv @ J_hat.T @ W @ s
        governor = (1.0 + alpha**2 * (d @ d) / shaping.speed_limit**2) ** -0.5
        y = y + alpha * (governor * d - J_hat.T @ s)
    v_dot = -Lambda * v + y  # (10)
    w = k_p * p + K_v * v + K_I * z
    I_d = -w / theta_K  # (9), K̂_N = diag(θ̂_K)

    if law.adapt and gains.L_1 is not None and gains.L_2 is not None:  # both given when adapting
        L_1 = np.broadcast_to(gains.L_1, (l,))
        L_2 = np.broadcast_to(gains.L_2, (n,))
        raw_J = regressor.Y(q, qd).T @ s  # Y_Jᵀ s(e)  (12)
        if law.composite:  # − Y_hᵀ Γ ε, ε = h(q, θ̂_J) − X
            epsilon = regressor.position(q, theta_J) - X
            Gamma = np.broadcast_to(gains.Gamma, epsilon.shape)
            raw_J = raw_J - regressor.Y_h(q).T @ (Gamma * epsilon)
        rate_J = L_1 * raw_J
        # Φ₁ (14): no rate past a bound the estimate sits on
        at_upper = (theta_J >= bounds.theta_J_max) & (rate_J >= 0.0)
        at_lower = (theta_J <= bounds.theta_J_min) & (rate_J <= 0.0)
        theta_J_dot = np.where(at_upper | at_lower, 0.0, rate_J)
        rate_K = -L_2 * qd * p  # (13)
        # Φ₂ (15): θ̂_K never falls below its bound
        theta_K_dot = np.where((theta_K <= bounds.theta_K_min) & (rate_K <= 0.0), 0.0, rate_K)
    else:
        theta_J_dot = np.zeros(l)
        theta_K_dot = np.zeros(n)

    J_hat_dot = regressor.jacobian_dot(q, qd, theta_J, theta_J_dot)  # dĴ/dt
    e_dot_hat = J_hat @ qd - X_r_dot  # ê̇ = Ĵ q̇ − Ẋ_r (Ẋ_r = 0 without a reference path)
    p_dot = J_hat_dot.T @ s + J_hat.T @ (s_prime * e_dot_hat) + barrier_rate
    w_dot = k_p * p_dot + K_v * v_dot + K_I * y
    I_d_dot = -w_dot / theta_K + w * theta_K_dot / theta_K**2
    return StepOneReference(e, I_d, I_d_dot, y, v_dot, theta_J_dot, theta_K_dot)
