r"""Seeded initial estimates around the truth, for runs with uncertain kinematics and motors.

Each uncertain quantity :math:`\theta` gets the initial estimate

.. math::

    \hat\theta = \theta (1 + \sigma \varepsilon), \qquad
    \varepsilon = \pm u, \quad u \sim \mathcal U[\tfrac12, 1], \text{ sign uniform},

with :math:`\sigma` the relative error (``kinematic_error`` for the link lengths θ_J,
``actuator_error`` for L, R, K_E and K_N): every estimate is wrong by between half and all of
the stated relative error, in a random direction. K̂_N (desired current, eq. 9) and K̂'_N
(voltage, eq. 36) start equal, as in the paper. Projection bounds (eq. 14) enclose both the
truth and the estimate with a margin:

.. math::

    \theta_{\min} = \min(\theta, \hat\theta) - \mu, \qquad
    \theta_{\max} = \max(\theta, \hat\theta) + \mu, \qquad
    \mu = \max(0.1, \sigma)\,|\theta| + 0.01\ \mathrm{m}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled_control.errors import InvalidParameterError
from rled_control.plant.actuators import Actuators

#: Absolute part of the bound margin μ [m].
BOUND_MARGIN_ABSOLUTE = 0.01
#: Smallest relative part of the bound margin μ.
BOUND_MARGIN_RELATIVE = 0.1


@dataclass(frozen=True)
class DrawnEstimates:
    """Initial estimates and bounds drawn around the truth.

    Attributes:
        theta_J: θ̂_J(0) (l,) [m].
        theta_J_min: lower projection bound (l,) [m].
        theta_J_max: upper projection bound (l,) [m].
        inductance: L̂(0) (n,) [H].
        resistance: R̂(0) (n,) [Ω].
        back_emf: K̂_E(0) (n,) [V·s/rad].
        torque_constant: K̂_N(0) = K̂'_N(0) (n,) [N·m/A].
        seed: the seed they were drawn with.
    """

    theta_J: np.ndarray
    theta_J_min: np.ndarray
    theta_J_max: np.ndarray
    inductance: np.ndarray
    resistance: np.ndarray
    back_emf: np.ndarray
    torque_constant: np.ndarray
    seed: int


def _check_error(name: str, value: float) -> float:
    value = float(value)
    if not 0.0 <= value < 1.0:
        raise InvalidParameterError(
            name, value, "a relative error must lie in [0, 1) (e.g. 0.2 for ±20 %)"
        )
    return value


def _perturb(rng: np.random.Generator, values: np.ndarray, error: float) -> np.ndarray:
    sign = rng.choice((-1.0, 1.0), size=values.shape)
    size = rng.uniform(0.5, 1.0, size=values.shape)
    return values * (1.0 + error * sign * size)


def draw_estimates(
    theta_J: np.ndarray,
    actuators: Actuators,
    kinematic_error: float,
    actuator_error: float,
    seed: int,
) -> DrawnEstimates:
    """Draw θ̂_J, L̂, R̂, K̂_E, K̂_N around the truth with the stated relative errors.

    Raises:
        InvalidParameterError: a relative error outside [0, 1).
    """
    kinematic = _check_error("kinematic_error", kinematic_error)
    actuator = _check_error("actuator_error", actuator_error)
    rng = np.random.default_rng(seed)
    theta = np.asarray(theta_J, dtype=float)
    theta_hat = _perturb(rng, theta, kinematic)
    margin = max(BOUND_MARGIN_RELATIVE, kinematic) * np.abs(theta) + BOUND_MARGIN_ABSOLUTE
    return DrawnEstimates(
        theta_J=theta_hat,
        theta_J_min=np.minimum(theta, theta_hat) - margin,
        theta_J_max=np.maximum(theta, theta_hat) + margin,
        inductance=_perturb(rng, actuators.inductance, actuator),
        resistance=_perturb(rng, actuators.resistance, actuator),
        back_emf=_perturb(rng, actuators.back_emf, actuator),
        torque_constant=_perturb(rng, actuators.torque_constant, actuator),
        seed=int(seed),
    )
