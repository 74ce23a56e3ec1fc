r"""SP-ID at one measurement, eqs. (9)-(15) and (36)-(40): the step form, the hot path of a run.

:meth:`SPIDController.step <rled_control.controllers.spid.law.SPIDController.step>`
delegates here; the maths, equation by equation, opens :mod:`rled_control.controllers.spid.law`.
Step 1 (I_d, İ_d, y and the rates of v, z, θ̂_J, θ̂_K) is
:meth:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw.evaluate`; this adds
the voltage (36) and the actuator adaptation (37)-(40). Optimised: few NumPy calls, no
validation beyond the state shape. The batch form (:mod:`~rled_control.controllers.spid.batch`),
the plain reference (:mod:`~rled_control.controllers.spid.reference`) and the compiled kernel
are checked against it (``tests/test_spid_reference.py`` to the bit, so the order of the
arithmetic below is part of the contract).

It reads the controller's own sized gains and precomputed layout (the attributes its
constructor validated): it is the controller's step method, kept in its own module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rled_control.controllers.spid.state import SPIDOutput
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

if TYPE_CHECKING:
    from rled_control.controllers.spid.law import SPIDController

__all__ = ["step"]


def step(controller: SPIDController, measurement: Measurement, state: np.ndarray) -> SPIDOutput:
    """Evaluate eqs. (9)-(15) and (36)-(40) on a measurement and the controller state.

    Args:
        controller: the SP-ID controller (its gains, step-1 law and state layout).
        measurement: X (m,), q, q̇, I (n,): everything the controller may see.
        state: the controller state (state_size,).

    Returns:
        :class:`SPIDOutput` of arrays allocated by this call (``y`` is a view of
        ``state_derivative``; ``desired_current`` and ``desired_current_rate`` share one
        buffer); the inputs are not modified.

    Raises:
        InvalidParameterError: ``state`` has the wrong shape.
    """
    x = state
    if x.shape != controller._state_shape:
        raise InvalidParameterError(
            "state", state, f"controller state must have shape {controller._state_shape}"
        )
    n = controller._n
    # step 1, (9)-(15): I_d, İ_d, y and the rates of v, z, θ̂_J, θ̂_K (into derivative)
    derivative = np.empty(controller._slices.size)
    step_one = controller._desired.evaluate(measurement, x, derivative)
    signals = np.empty((4, n))  # rows İ_d, I_d, q̇, y: the regressors of (36)-(40)
    signals[0] = step_one.desired_current_rate
    signals[1] = step_one.desired_current
    signals[2] = measurement.qd
    signals[3] = step_one.y
    I_d = signals[1]

    I_tilde = measurement.I - I_d  # Ĩ [A]
    # u = L̂ İ_d + R̂ I_d + K̂_E q̇ − diag(y) θ̂_K'N − K_D Ĩ  (36) [V]
    u = controller._signs_4.dot(x[controller._actuator_start :].reshape(4, n) * signals)
    u -= controller._K_D * I_tilde
    if controller._adapt:
        # (37)-(40): rates = (−L_L, −L_R, −L_E, +L_N) ⊙ (İ_d, I_d, q̇, y) ⊙ Ĩ
        rates = derivative[controller._actuator_start :].reshape(4, n)
        np.multiply(signals, I_tilde, out=rates)
        rates *= controller._actuator_gains
    return SPIDOutput(u, derivative, I_d, signals[0], step_one.error, step_one.y)
