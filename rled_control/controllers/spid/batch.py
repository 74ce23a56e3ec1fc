r"""SP-ID on a batch of N samples, written plainly: the batch form of the law.

:meth:`SPIDController.evaluate_many
<rled_control.controllers.spid.law.SPIDController.evaluate_many>`,
and ``prediction_error_many`` delegate here. The step form
(:mod:`~rled_control.controllers.spid.step`) is optimised for one sample; this one is written
equation by equation over a leading batch axis: it records the outputs of a continuous-time
run in one pass (instead of one step per output sample) and is an independent check of the
step form (``tests/test_spid.py``, ``tests/test_spid_reference.py``). Step 1 on the batch is
:meth:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw.evaluate_many`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.controllers.spid.state import SPIDOutput
from rled_control.controllers.spid.values import SPIDBounds
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.controllers.spid.law import SPIDController

__all__ = ["evaluate_many", "prediction_error_many"]


def evaluate_many(
    controller: SPIDController,
    X: ArrayLike,  # noqa: N803 (paper symbol)
    q: ArrayLike,
    qd: ArrayLike,
    I: ArrayLike,  # noqa: E741, N803
    states: ArrayLike,
) -> SPIDOutput:
    """The law of :meth:`SPIDController.step` on a batch of N samples (reference form).

    The estimates are the controller's :meth:`SPIDController.estimates_many` of ``states``
    (θ̂_J and θ̂_K projected onto their bounds); it reads the controller's sized gains.

    Args:
        controller: the SP-ID controller.
        X: task positions (N, m). [m]
        q: joint positions (N, n).
        qd: joint velocities (N, n).
        I: currents (N, n). [A]
        states: controller states (N, state_size).

    Returns:
        :class:`SPIDOutput` with a leading batch axis on every field.

    Raises:
        InvalidParameterError: ``states`` is not (N, state_size).
    """
    X = np.asarray(X, dtype=float)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    current = np.asarray(I, dtype=float)
    x = np.asarray(states, dtype=float)
    if x.ndim != 2 or x.shape[1] != controller.state_size:
        raise InvalidParameterError(
            "states", x.shape, f"must have shape (N, {controller.state_size})"
        )
    blocks = controller.estimates_many(x)
    clock = controller._slices.tau  # τ, with a reference path (None without)
    tau = None if clock is None else x[:, clock.start]
    batch = controller._desired.evaluate_many(  # step 1, (9)-(15)
        X, q, qd, blocks.v, blocks.z, blocks.theta_J, blocks.theta_K, tau=tau
    )
    e, I_d, I_d_dot, y = batch.error, batch.desired_current, batch.desired_current_rate, batch.y
    if I_d_dot is None:  # rate=True (the default) always gives it
        raise RuntimeError("the desired-current step returned no rate")
    count = x.shape[0]
    I_tilde = current - I_d
    u = (  # (36)
        blocks.theta_L * I_d_dot
        + blocks.theta_R * I_d
        + blocks.theta_KE * qd
        - controller._K_D * I_tilde
        - y * blocks.theta_KN_prime
    )
    if controller._adapt:
        rates = [
            -controller._L_L * I_d_dot * I_tilde,  # (37)
            -controller._L_R * I_d * I_tilde,  # (38)
            -controller._L_E * qd * I_tilde,  # (39)
            controller._L_N * y * I_tilde,  # (40)
        ]
    else:
        rates = [np.zeros((count, controller._n))] * 4
    tau_dot = np.ones((count, 0 if clock is None else 1))  # τ̇ = 1
    derivative = np.concatenate(
        (batch.v_dot, y, batch.theta_J_dot, batch.theta_K_dot, tau_dot, *rates), axis=1
    )
    return SPIDOutput(u, derivative, I_d, I_d_dot, e, y)


def prediction_error_many(
    regressor: KinematicRegressorLike,
    bounds: SPIDBounds,
    X: ArrayLike,  # noqa: N803 (paper symbol)
    q: ArrayLike,
    theta_J: ArrayLike,
) -> np.ndarray:
    r"""The believed tip's error :math:`\varepsilon = h(q, \hat\theta_J) - X`, for a batch.

    θ̂_J is projected onto ``bounds`` first, as the controller does.

    Args:
        regressor: the kinematic regressor (its ``position`` h(q, θ̂_J)).
        bounds: the projection bounds of θ̂_J.
        X: task positions (N, m). [m]
        q: joint positions (N, n).
        theta_J: kinematic estimates θ̂_J (N, l). [m]

    Returns:
        ε (N, m). [m]
    """
    X = np.asarray(X, dtype=float)
    q = np.asarray(q, dtype=float)
    theta = np.clip(np.asarray(theta_J, dtype=float), bounds.theta_J_min, bounds.theta_J_max)
    position = regressor.position
    believed = np.array([position(q[i], theta[i]) for i in range(len(theta))])
    return believed.reshape(X.shape) - X
