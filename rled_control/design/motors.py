r"""Default motors and viscous damping for an arm whose URDF gives none (the true plant).

**Motors** (per joint j), with :math:`G_j = \max_{\mathcal Q}|g_j|` and
:math:`\bar M_j = \max_{\mathcal Q} M_{jj}` over the seeded sample :math:`\mathcal Q` of
:mod:`rled_control.design.workspace`:

.. math::

    K_{N,j} = K_{E,j} = \frac{\max(2 G_j,\ \bar M_j \ddot q_{\mathrm{nom}},\ \tau_{\min})}
        {I_{\mathrm{rated}}}, \quad R_j = R_0, \quad L_j = \tau_e R_0, \quad
    \bar u_j = 2\,(R_j I_{\mathrm{rated}} + K_{E,j}\,\omega_{\mathrm{rated},j}),

so the rated current (:data:`RATED_CURRENT`) holds twice the worst gravity torque and
accelerates the largest inertia at :data:`NOMINAL_ACCELERATION`; the supply
:math:`\bar u_j` (the plant clips u to it) holds the rated current at the rated speed, twice.
:math:`\tau_e` = 10 ms and :math:`K_D = 10 \hat R` give a current loop
:math:`\omega_c = (\hat R + K_D)/\hat L \approx 1100` 1/s (:mod:`rled_control.design.loop_gains`);
in sampled-data mode :math:`K_D` is lowered so that :math:`h\,\omega_c \le 0.5`.

**Damping**: :math:`B_j` = :data:`DAMPING_PER_INERTIA` :math:`\bar M_j`.

These size the *true* plant of a scenario built from an arm
(:func:`rled_control.design.from_arm.scenario_from_arm`); the controller's designer sees only
the drawn estimates of them (:mod:`rled_control.design.uncertainty`).
"""

from __future__ import annotations

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.design.workspace import gravity_torque_bound, joint_inertia_bound
from rled_control.plant.actuators import Actuators

__all__ = [
    "DAMPING_PER_INERTIA",
    "ELECTRICAL_TIME_CONSTANT",
    "MINIMUM_TORQUE",
    "NOMINAL_ACCELERATION",
    "RATED_CURRENT",
    "RATED_SPEED",
    "RESISTANCE",
    "SUPPLY_MARGIN",
    "default_actuators",
    "default_damping",
]

#: Rated current [A] of every default motor.
RATED_CURRENT = 5.0  # [A]
#: Smallest torque [N·m] a default motor is sized for (wrist joints with almost no load).
MINIMUM_TORQUE = 0.5  # [N·m]
#: Joint acceleration the rated current gives on the largest joint inertia [rad/s²].
NOMINAL_ACCELERATION = 60.0  # [rad/s²]
#: Default armature resistance R_0 [Ω].
RESISTANCE = 2.0  # [Ω]
#: Default electrical time constant τ_e = L/R [s].
ELECTRICAL_TIME_CONSTANT = 0.01  # [s]
#: Speed [rad/s or m/s] a default motor is rated for (at most the URDF's velocity limit).
RATED_SPEED = 2.0  # [rad/s]
#: Supply voltage per unit of R I_rated + K_E ω_rated [-].
SUPPLY_MARGIN = 2.0
#: True viscous damping per unit of the largest joint inertia [1/s] (B_j = 0.5 M̄_j).
DAMPING_PER_INERTIA = 0.5  # [1/s]


def default_actuators(arm: ArmModel, seed: int = 0) -> Actuators:
    r"""Motors whose rated current holds 2 G_j and accelerates M̄_j at the nominal rate.

    Each carries its rating (:data:`RATED_CURRENT`) and a supply voltage
    :math:`\bar u_j = m (R I_{rated} + K_{E,j} \omega_j)`, :math:`m` =
    :data:`SUPPLY_MARGIN`, :math:`\omega_j` = :data:`RATED_SPEED` or the URDF's velocity limit
    if lower: what the motor needs to hold its rated current at its rated speed, twice.
    """
    torque = np.maximum(
        2.0 * gravity_torque_bound(arm, seed),
        NOMINAL_ACCELERATION * joint_inertia_bound(arm, seed),
    )
    torque_constant = np.maximum(torque, MINIMUM_TORQUE) / RATED_CURRENT  # [N·m/A]
    resistance = np.full(arm.n, RESISTANCE)
    speed = np.minimum(RATED_SPEED, np.asarray(arm.velocity_limits, dtype=float))
    supply = SUPPLY_MARGIN * (resistance * RATED_CURRENT + torque_constant * speed)  # [V]
    return Actuators(
        inductance=ELECTRICAL_TIME_CONSTANT * resistance,
        resistance=resistance,
        back_emf=torque_constant.copy(),
        torque_constant=torque_constant,
        voltage_limit=supply,
        rated_current=np.full(arm.n, RATED_CURRENT),
    )


def default_damping(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """True viscous damping B_j = 0.5 M̄_j [N·m·s/rad], for arms whose URDF gives none."""
    return DAMPING_PER_INERTIA * joint_inertia_bound(arm, seed)
