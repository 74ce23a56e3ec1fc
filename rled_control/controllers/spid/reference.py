r"""The SP-ID law, (9)-(15) and (36)-(40), written once plainly at one sample: the oracle.

:class:`~rled_control.controllers.spid.law.SPIDController` evaluates the law in an optimised
one-sample form (:meth:`~rled_control.controllers.spid.law.SPIDController.step`, the hot
path) and a vectorised batch form
(:meth:`~rled_control.controllers.spid.law.SPIDController.evaluate_many`), and the compiled
kernel has a third (:mod:`rled_control.compiled`). :func:`spid_reference` is the law as the
paper's equations read, for the tests to hold the three against: step 1 by
:func:`~rled_control.controllers.desired_current.reference.desired_current_reference`, then,
with :math:`\tilde I = I - I_d`,

.. math::

    u &= \hat L \dot I_d + \hat R I_d + \hat K_E \dot q - K_D \tilde I
        - \operatorname{diag}(y)\hat\theta_{K'_N} \qquad (36) \\
    \dot{\hat\theta}_L &= -L_L \operatorname{diag}(\dot I_d)\tilde I \quad (37), \qquad
    \dot{\hat\theta}_R = -L_R \operatorname{diag}(I_d)\tilde I \quad (38) \\
    \dot{\hat\theta}_{K_E} &= -L_E \operatorname{diag}(\dot q)\tilde I \quad (39), \qquad
    \dot{\hat\theta}_{K'_N} = L_N \operatorname{diag}(y)\tilde I \quad (40)

(the rates zero when the controller does not adapt). The extensions the law has are in step
1: the joint-limit barrier and the composite term Γ.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rled_control.controllers.desired_current.reference import desired_current_reference
from rled_control.controllers.spid.law import SPIDController
from rled_control.measurement import Measurement

__all__ = ["SPIDReference", "spid_reference"]


class SPIDReference(NamedTuple):
    """The SP-ID law at one sample, every quantity by its equation.

    Attributes:
        voltage: u of (36) (n,). [V]
        state_derivative: the controller state's rate, laid out as the state
            ``[v̇, ż = y, θ̂̇_J, θ̂̇_K, θ̂̇_L, θ̂̇_R, θ̂̇_KE, θ̂̇_K'N]``, with τ̇ = 1 after θ̂̇_K
            when the law has a reference path.
        desired_current: I_d of (9) (n,). [A]
        desired_current_rate: İ_d (n,). [A/s]
        error: e = X − X_d (m,). [m]
        y: y of (11) (n,).
    """

    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    desired_current_rate: np.ndarray
    error: np.ndarray
    y: np.ndarray


def spid_reference(
    controller: SPIDController, measurement: Measurement, state: np.ndarray
) -> SPIDReference:
    """The SP-ID law of ``controller`` at a measurement and a controller state.

    Args:
        controller: the controller whose gains, bounds, target, saturation and barrier are
            used (its law's public description only).
        measurement: X (m,), q, q̇, I (n,).
        state: the controller state (state_size,).

    Returns:
        The :class:`SPIDReference`.
    """
    blocks = controller.unpack_state(np.asarray(state, dtype=float))
    gains = controller.gains
    n = len(measurement.q)
    step_one = desired_current_reference(
        controller.desired_current_law,
        measurement.X,
        measurement.q,
        measurement.qd,
        blocks.v,
        blocks.z,
        blocks.theta_J,
        blocks.theta_K,
        tau=getattr(blocks, "tau", None),  # the reference path's clock, when the state has one
    )
    I_d, I_d_dot, y = step_one.desired_current, step_one.desired_current_rate, step_one.y
    qd = measurement.qd
    I_tilde = measurement.I - I_d  # Ĩ [A]
    K_D = np.broadcast_to(gains.K_D, (n,))
    u = (  # (36)
        blocks.theta_L * I_d_dot
        + blocks.theta_R * I_d
        + blocks.theta_KE * qd
        - K_D * I_tilde
        - y * blocks.theta_KN_prime
    )
    if controller.adapt:
        L_L, L_R, L_E, L_N = (
            np.broadcast_to(g, (n,)) for g in (gains.L_L, gains.L_R, gains.L_E, gains.L_N)
        )
        actuator_rates = [
            -L_L * I_d_dot * I_tilde,  # (37)
            -L_R * I_d * I_tilde,  # (38)
            -L_E * qd * I_tilde,  # (39)
            L_N * y * I_tilde,  # (40)
        ]
    else:
        actuator_rates = [np.zeros(n)] * 4
    clock = [] if controller.desired_current_law.reference_path is None else [np.ones(1)]  # τ̇
    derivative = np.concatenate(
        (step_one.v_dot, y, step_one.theta_J_dot, step_one.theta_K_dot, *clock, *actuator_rates)
    )
    return SPIDReference(u, derivative, I_d, I_d_dot, step_one.error, y)
