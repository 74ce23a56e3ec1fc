r"""Step 1, (9)-(15), on a batch of N samples, written plainly: the batch form of the law.

:meth:`DesiredCurrentLaw.evaluate_many
<rled_control.controllers.desired_current.law.DesiredCurrentLaw.evaluate_many>` delegates
here. The step form (:mod:`~rled_control.controllers.desired_current.step`) is optimised for
one sample; this one is written equation by equation over a leading batch axis, and records
the outputs of a continuous-time run in one pass. The two are checked
against each other and against the plain reference
(:mod:`rled_control.controllers.desired_current.reference`); the compiled kernel is a third
form (``tests/test_spid_reference.py`` compares them to the bit, so the order of the
arithmetic below is part of the contract).

It reads the law's own sized gains, bounds and regressor shortcuts (the attributes its
constructor validated): it is the law's batch method, kept in its own module. With a
reference path it takes the clock τ (N,) and changes e, y and ê̇ on the rows before T* only
(:mod:`~rled_control.controllers.desired_current.moving_setpoint`). A velocity shaping adds
α p_S to y (:mod:`~rled_control.controllers.desired_current.shaping`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rled_control.controllers.desired_current.values import DesiredCurrentBatch
from rled_control.controllers.parts.projection import project_kinematic, project_positive

if TYPE_CHECKING:
    from rled_control.controllers.desired_current.law import DesiredCurrentLaw

__all__ = ["evaluate_many"]


def evaluate_many(
    law: DesiredCurrentLaw,
    X: np.ndarray,  # noqa: N803 (paper symbol)
    q: np.ndarray,
    qd: np.ndarray,
    v: np.ndarray,
    z: np.ndarray,
    theta_J: np.ndarray,
    theta_K: np.ndarray,
    rate: bool = True,
    tau: np.ndarray | None = None,
) -> DesiredCurrentBatch:
    """The law of :meth:`DesiredCurrentLaw.evaluate` on a batch of N samples, written plainly.

    Args:
        law: the step-1 law (its gains, target, saturation, barrier, bounds, regressor).
        X: task positions (N, m). [m]
        q: joint positions (N, n).
        qd: joint velocities (N, n).
        v: filter states (N, n).
        z: integrals (N, n).
        theta_J: θ̂_J (N, l), already projected onto its bounds. [m]
        theta_K: θ̂_K (N, n), already projected. [N·m/A]
        rate: also compute İ_d.
        tau: the clock τ (N,), needed when the law has a reference path (ignored otherwise).

    Raises:
        ValueError: a law with a reference path and no ``tau``.
    """
    count = q.shape[0]
    e = X - law._target
    path = law._path if law._reference_path is not None else None
    if path is not None:  # the moving set-point: rows before T* only (moving_setpoint.py)
        if tau is None:
            raise ValueError("a law with a reference path needs the clock tau (N,)")
        before, setpoint = path.many(tau)
        e[before] = X[before] - setpoint.position  # e = X − X_r(τ)
    s = law._saturation.s(e)
    s_prime = law._saturation.s_prime(e)
    J = np.array([law._jacobian(q[i], theta_J[i]) for i in range(count)])
    J = J.reshape(count, law._m, law._n)
    JTs = np.einsum("kmn,km->kn", J, s)  # Ĵᵀ s(e)
    barrier_rate = np.zeros_like(qd)
    if law._barrier is not None:  # extension: p = Ĵᵀ s(e) + ∇𝓑(q)
        barrier = law._barrier.terms(q)
        JTs = JTs + barrier.gradient
        barrier_rate = barrier.curvature * qd
    y = qd + law._alpha * JTs  # (11)
    if path is not None:  # y = q̇ − φ q̇_p + α (p + p_N), before T*
        if path.feed_forward:
            y[before] = y[before] - setpoint.joint_rates
        if path.null_space_gain > 0.0:
            pull = path.null_space_pull(J[before], q[before], setpoint.joints)
            y[before] = y[before] + law._alpha * pull
    if law._shaping is not None:  # + α p_S (shaping.py)
        y = y + law._shaping.offset(J, s, q)
    v_dot = -law._Lambda * v + y  # (10)
    if law._adapt:
        Y = np.array([law._Y(q[i], qd[i]) for i in range(count)])
        Y = Y.reshape(count, law._m, law._l)
        raw_J = np.einsum("kml,km->kl", Y, s)  # Y_Jᵀ s(e)
        if law._composite:  # − Y_hᵀ Γ ε, ε = h(q, θ̂_J) − X
            believed = np.array([law._position(q[i], theta_J[i]) for i in range(count)])
            epsilon = believed.reshape(X.shape) - X
            Y_h = np.array([law._Y_h(q[i]) for i in range(count)])
            Y_h = Y_h.reshape(count, law._m, law._l)
            raw_J = raw_J - np.einsum("kml,km->kl", Y_h, law._Gamma * epsilon)
        theta_J_dot = project_kinematic(  # (12), (14)
            theta_J, law._L_1 * raw_J, law._theta_J_min, law._theta_J_max
        )
        if not law._complete:
            theta_K_dot = project_positive(  # (13), (15)
                theta_K, -law._L_2 * qd * JTs, law._theta_K_min
            )
    else:
        theta_J_dot = np.zeros((count, law._l))
        theta_K_dot = np.zeros((count, law._n))
    w = law._k_p * JTs + law._K_v * v + law._K_I * z
    I_d = -w / theta_K  # (9)
    if law._complete:  # (13c), (15)
        theta_K_dot = project_positive(theta_K, law._L_2_complete * y * I_d, law._theta_K_min)
    if not rate:
        return DesiredCurrentBatch(e, I_d, None, y, v_dot, theta_J_dot, theta_K_dot)
    J_dot = np.array(
        [law._jacobian_dot(q[i], qd[i], theta_J[i], theta_J_dot[i]) for i in range(count)]
    ).reshape(count, law._m, law._n)
    e_dot_hat = np.einsum("kmn,kn->km", J, qd)  # Ĵ q̇
    if path is not None:  # ê̇ = Ĵ q̇ − Ẋ_r(τ), before T*
        e_dot_hat[before] = e_dot_hat[before] - setpoint.velocity
    w_dot = (
        law._k_p * np.einsum("kmn,km->kn", J_dot, s)
        + law._k_p * np.einsum("kmn,km->kn", J, s_prime * e_dot_hat)
        + law._k_p * barrier_rate
        + law._K_v * v_dot
        + law._K_I * y
    )
    I_d_dot = -w_dot / theta_K + w * theta_K_dot / theta_K**2
    return DesiredCurrentBatch(e, I_d, I_d_dot, y, v_dot, theta_J_dot, theta_K_dot)
