r"""Step 1, (9)-(15), at one measurement: the step form of the law, the hot path of a run.

:meth:`DesiredCurrentLaw.evaluate
<rled_control.controllers.desired_current.law.DesiredCurrentLaw.evaluate>` delegates here;
the maths, equation by equation, and the derivation of İ_d open
:mod:`rled_control.controllers.desired_current.law`. Optimised: few NumPy calls, no
validation, the rates written into the caller's derivative buffer. The batch form
(:mod:`~rled_control.controllers.desired_current.batch`), the plain reference
(:mod:`~rled_control.controllers.desired_current.reference`) and the compiled kernel are
checked against it (``tests/test_spid_reference.py`` to the bit, so the order of the
arithmetic below is part of the contract).

It reads the law's own sized gains, bounds, hot-path test box and regressor shortcuts (the
attributes its constructor validated and precomputed): it is the law's step method, kept in
its own module.

With a reference path (:mod:`~rled_control.controllers.desired_current.moving_setpoint`),
before T*: e = X − X_r(τ), y gets −q̇_p (feed-forward) then + α p_N (null space) after
q̇ + α p, ê̇ = Ĵq̇ − Ẋ_r in ẇ, and τ̇ = 1 is written; from T* on only τ̇ = 1 differs.
With a velocity shaping (:mod:`~rled_control.controllers.desired_current.shaping`) y gets
+ α p_S last; İ_d sees it through y only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rled_control.controllers.desired_current.values import DesiredCurrent
from rled_control.controllers.parts.projection import project_kinematic, project_positive
from rled_control.measurement import Measurement

if TYPE_CHECKING:
    from rled_control.controllers.desired_current.law import DesiredCurrentLaw

__all__ = ["evaluate"]


def evaluate(
    law: DesiredCurrentLaw,
    measurement: Measurement,
    x: np.ndarray,
    derivative: np.ndarray,
    rate: bool = True,
) -> DesiredCurrent:
    """Evaluate (9)-(15) at a measurement; write the head's rates into ``derivative``.

    Without adaptation every entry of ``derivative`` from θ̂_J's on is set to zero: the
    caller writes its own blocks after this call.

    Args:
        law: the step-1 law (its gains, target, saturation, barrier, bounds, regressor).
        measurement: X (m,), q, q̇, I (n,).
        x: the controller state, whose head is ``[v, z, θ̂_J, θ̂_K]`` (then τ with a path).
        derivative: the controller's state-derivative buffer (same length as ``x``).
        rate: also compute İ_d (which needs dĴ/dt).

    Returns:
        :class:`DesiredCurrent`.
    """
    n = law._n
    n2 = 2 * n
    sl = law._slices
    q = measurement.q
    qd = measurement.qd
    theta_J = x[sl.theta_J]
    theta_K = x[sl.theta_K]
    # Near a bound (hot-path test), the estimate is the projection of the integrator's
    # state onto the box: an ODE solver's step may cross a bound by its tolerance.
    near_bound = bool(np.count_nonzero(np.abs(x[law._JK] - law._JK_mid) >= law._JK_half))
    if near_bound:
        theta_J = np.clip(theta_J, law._theta_J_min, law._theta_J_max)
        theta_K = np.maximum(theta_K, law._theta_K_min)

    # the moving set-point (an extension, moving_setpoint.py): None without a path or at τ ≥ T*,
    # where everything below is the paper's arithmetic unchanged
    setpoint = None if sl.tau is None else law._path.at(x[law._tau_index])
    if setpoint is None:
        error = measurement.X - law._target
    else:
        error = measurement.X - setpoint.position  # e = X − X_r(τ)
    s, s_prime = law._s_and_prime(error)  # s(e), s'(e)
    J = law._jacobian(q, theta_J)  # Ĵ (m, n)
    JTs = s.dot(J)  # Ĵᵀ s(e)   (s.dot(J) == J.T @ s)
    barrier_curvature = None
    if law._barrier is not None and law._barrier.inside_zone(q):
        # extension: p = Ĵᵀ s(e) + ∇𝓑(q) replaces Ĵᵀ s(e) in (9)-(11), (13)
        barrier = law._barrier.terms(q)
        JTs = JTs + barrier.gradient
        barrier_curvature = barrier.curvature

    y = derivative[n:n2]  # ż = y  (9)
    np.multiply(JTs, law._alpha, out=y)
    y += qd  # y = q̇ + α Ĵᵀ s(e)  (11)
    if setpoint is not None:  # y = q̇ − φ q̇_p + α (p + p_N)
        if law._path.feed_forward:
            y -= setpoint.joint_rates
        if law._path.null_space_gain > 0.0:
            y += law._alpha * law._path.null_space_pull(J, q, setpoint.joints)
    if law._shaping is not None:  # + α p_S, p_S = ϱ d − Ĵᵀ s(e) (shaping.py)
        y += law._shaping.offset(J, s, q)
    v_dot = derivative[:n]
    np.multiply(law._Lambda, x[:n], out=v_dot)
    np.subtract(y, v_dot, out=v_dot)  # v̇ = −Λ v + y  (10)

    if law._adapt:
        theta_J_dot = derivative[sl.theta_J]  # L₁ Y_Jᵀ s(e)  (12)
        rate_J = s.dot(law._Y(q, qd))
        if law._composite:  # − L₁ Y_hᵀ Γ ε,  ε = h(q, θ̂_J) − X
            epsilon = law._position(q, theta_J) - measurement.X
            rate_J -= (law._Gamma * epsilon).dot(law._Y_h(q))
        np.multiply(law._L_1, rate_J, out=theta_J_dot)
        theta_K_dot = derivative[sl.theta_K]  # −L₂ diag(q̇) Ĵᵀ s(e)  (13)
        if not law._complete:  # (13c) needs I_d: below
            np.multiply(law._neg_L_2, qd, out=theta_K_dot)
            theta_K_dot *= JTs
        # Φ₁ (14), Φ₂ (15): only needed when θ̂_J or θ̂_K touches a bound
        if near_bound:
            derivative[sl.theta_J] = project_kinematic(
                theta_J, theta_J_dot, law._theta_J_min, law._theta_J_max
            )
            if not law._complete:
                derivative[sl.theta_K] = project_positive(theta_K, theta_K_dot, law._theta_K_min)
    else:
        theta_J_dot = law._zero_l
        theta_K_dot = law._zero_n
        derivative[sl.theta_J.start :] = 0.0
    if sl.tau is not None:
        derivative[law._tau_index] = 1.0  # τ̇ = 1

    # w = Ĵᵀ k_p s(e) + K_v v + K_I z,  I_d = −w / θ̂_K  (9)
    w = law._KvKI.dot(x[:n2])
    w += law._k_p * JTs
    minus_inverse_K = np.divide(-1.0, theta_K)
    I_d = np.multiply(w, minus_inverse_K)  # [A]
    if law._complete:  # (13c): θ̂̇_K = Φ₂ L₂ᶜ diag(y) I_d
        np.multiply(law._L_2_complete * y, I_d, out=theta_K_dot)
        if near_bound:
            derivative[sl.theta_K] = project_positive(theta_K, theta_K_dot, law._theta_K_min)
    if not rate:
        return DesiredCurrent(I_d, None, y, error)

    # ẇ = (dĴ/dt)ᵀ k_p s + Ĵᵀ k_p (s' ⊙ Ĵ q̇) + K_v v̇ + K_I y,  with (v̇, y) = derivative[:2n]
    J_dot = law._jacobian_dot(q, qd, theta_J, theta_J_dot)
    w_dot = s.dot(J_dot)
    if setpoint is None:
        w_dot += (s_prime * J.dot(qd)).dot(J)
    else:  # ê̇ = Ĵ q̇ − Ẋ_r(τ)
        w_dot += (s_prime * (J.dot(qd) - setpoint.velocity)).dot(J)
    if barrier_curvature is not None:  # d/dt ∇𝓑 = diag(∇²𝓑) q̇
        w_dot += barrier_curvature * qd
    w_dot *= law._k_p
    w_dot += law._KvKI.dot(derivative[:n2])
    # İ_d = −ẇ/θ̂_K + w θ̂̇_K/θ̂_K² = −(ẇ + I_d θ̂̇_K)/θ̂_K  [A/s]
    if law._adapt:
        I_d_dot = np.multiply(I_d, theta_K_dot)
        I_d_dot += w_dot
        I_d_dot *= minus_inverse_K
    else:
        I_d_dot = np.multiply(w_dot, minus_inverse_K)
    return DesiredCurrent(I_d, I_d_dot, y, error)
