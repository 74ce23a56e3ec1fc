r"""The design model: the SP-ID law on the rigid arm, linearised at rest (no motors, I = I_d).

:func:`mechanical_loop_modes` is the model the α rule of :mod:`rled_control.design.spid_rules`
keeps damped at least :data:`~rled_control.design.loop_gains.LEAST_DAMPING` and reads the
predicted settling time from; :func:`scalar_loop_roots` is the scalar loop (M = 1, one task
direction) the gain ratios of :mod:`rled_control.design.loop_gains` are derived from.
:func:`rled_control.analysis.linearization.linearise_closed_loop` linearises the full law
(motors and adaptation included) and agrees with this model in the ideal-current limit.
"""

from __future__ import annotations

import numpy as np

from rled_control.design.loop_gains import INTEGRAL_RATE

__all__ = ["mechanical_loop_modes", "scalar_loop_roots"]


def mechanical_loop_modes(
    mass: np.ndarray,
    jacobian: np.ndarray,
    gravity_stiffness: np.ndarray,
    *,
    alpha: float,
    k_p: float,
    K_v: np.ndarray,
    K_I: np.ndarray,
    Lambda: np.ndarray,
) -> np.ndarray:
    r"""Eigenvalues of the law (9)-(11) on the rigid arm, linearised at rest at the target.

    The design model of :func:`~rled_control.design.spid_rules.default_gains` (certainty
    equivalence: I = I_d, K̂_N = K_N, Ĵ = J, s'(0) = 1), in (δq, δq̇, v, z) with :math:`P = J^T J`:

    .. math::

        M \delta\ddot q = -k_p P \delta q - K_v v - K_I z - \partial_q g\, \delta q,
        \quad \dot v = -\Lambda v + \delta\dot q + \alpha P \delta q,
        \quad \dot z = \delta\dot q + \alpha P \delta q .
    """
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    P = jacobian.T @ jacobian
    zero, eye = np.zeros((n, n)), np.eye(n)
    system = np.block(
        [
            [zero, eye, zero, zero],
            [-inverse @ (k_p * P + gravity_stiffness), zero, -inverse * K_v, -inverse * K_I],
            [alpha * P, eye, -np.diag(Lambda), zero],
            [alpha * P, eye, zero, zero],
        ]
    )
    return np.linalg.eigvals(system)


def scalar_loop_roots(
    outer_rate: float,
    integral_rate: float = INTEGRAL_RATE,
    velocity_rate: float = 1.0,
    filter_bandwidth: float = 1.0,
    task_stiffness: float = 0.0,
) -> np.ndarray:
    r"""Roots of the scalar closed loop (M = 1, I = I_d) the ratios of the gain rule come from.

    .. math::

        s^3 (s + \Lambda) + k_p j^2 s (s + \Lambda) + (K_v s + K_I (s + \Lambda))(s + a) = 0,
        \quad K_v = \Lambda D, \ K_I = r D, \ D = \omega_v

    Args:
        outer_rate: a = α j² [1/s].
        integral_rate: r = K_I / D [1/s].
        velocity_rate: ω_v = D / M [1/s].
        filter_bandwidth: Λ [1/s].
        task_stiffness: k_p j² / M [1/s²].
    """
    damping = velocity_rate
    spring = np.polymul([1.0, 0.0, task_stiffness], [1.0, filter_bandwidth, 0.0])
    integral = np.polymul(
        [
            damping * filter_bandwidth + integral_rate * damping,
            integral_rate * damping * filter_bandwidth,
        ],
        [1.0, outer_rate],
    )
    return np.roots(np.polyadd(spring, integral))
