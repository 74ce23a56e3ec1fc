"""The paper's simulation (Liu & Poignet, section IV; DESIGN.md section 3), set up in Python.

Shared by the controller, simulation and result tests and by ``benchmarks/bench_controller.py``.
Everything true (arm, actuators, damping) goes into the plant; the controller gets only the
regressor, the target and its own gains, estimates and bounds.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.controllers.spid.law import SPIDBounds, SPIDController, SPIDEstimates, SPIDGains
from rled_control.kinematics import KinematicRegressor
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import RLEDPlant
from tests.arms import load_arm

X0 = np.array([0.8, 0.32])  # [m] initial tip position
TARGET = np.array([0.5, 0.55])  # [m] X_d
HORIZON = 10.0  # [s] (A10)

#: true motors (section IV) and damping B (A5)
ACTUATORS = Actuators(
    inductance=[1.0, 1.0],
    resistance=[15.0, 15.0],
    back_emf=[10.0, 8.0],
    torque_constant=[10.0, 8.0],
)
DAMPING = np.array([1.0, 1.0])  # [N·m·s/rad]

#: projection bounds (A7)
BOUNDS = SPIDBounds(theta_J_min=[0.1, 0.1, -0.5], theta_J_max=[1.0, 1.2, 0.5], theta_K_min=1e-3)

#: the paper's gains (section IV), L_L = 3 I (A8)
GAINS: dict[str, float] = {
    "k_p": 200.0,
    "K_v": 1000.0,
    "K_I": 260.0,
    "Lambda": 12.0,
    "alpha": 5.0,
    "K_D": 300.0,
    "L_1": 1.0,
    "L_2": 1.0,
    "L_L": 3.0,
    "L_R": 3.0,
    "L_E": 3.0,
    "L_N": 3.0,
}


def theta_J_from_paper(l1: float, l2: float, l_o: float, q0_deg: float) -> np.ndarray:
    """A4: θ_J = (joint-2 origin x, tip x, tip y) = (l1, l2 + l_o cos q0, l_o sin q0) [m]."""
    q0 = math.radians(q0_deg)
    return np.array([l1, l2 + l_o * math.cos(q0), l_o * math.sin(q0)])


def estimates(case: int) -> SPIDEstimates:
    """The paper's initial estimates of case 1 or case 2 (section IV)."""
    if case == 1:
        return SPIDEstimates(
            theta_J=theta_J_from_paper(0.5, 0.5, 0.25, 45.0),
            theta_K=[15.0, 12.0],
            theta_L=[2.5, 2.5],
            theta_R=[10.0, 12.0],
            theta_KE=[15.0, 10.0],
            theta_KN_prime=[15.0, 12.0],
        )
    if case == 2:
        return SPIDEstimates(
            theta_J=theta_J_from_paper(0.6, 0.6, 0.35, 60.0),
            theta_K=[15.0, 15.0],
            theta_L=[3.5, 3.5],
            theta_R=[10.0, 10.0],
            theta_KE=[15.0, 15.0],
            theta_KN_prime=[15.0, 15.0],
        )
    raise ValueError(f"case must be 1 or 2, got {case}")


def exact_estimates() -> SPIDEstimates:
    """Estimates equal to the true values (θ_J from the paper's numbers, true motors)."""
    return SPIDEstimates(
        theta_J=theta_J_from_paper(0.4318, 0.4318, 0.2, 30.0),
        theta_K=ACTUATORS.torque_constant,
        theta_L=ACTUATORS.inductance,
        theta_R=ACTUATORS.resistance,
        theta_KE=ACTUATORS.back_emf,
        theta_KN_prime=ACTUATORS.torque_constant,
    )


def arm() -> ArmModel:
    """The true arm (robots/urdf/liu_poignet_2link.urdf, tip 'tip', axes 'xy', gravity −y)."""
    return load_arm("paper")


@cache
def regressor() -> KinematicRegressor:
    """The kinematic regressor of the paper arm (structure only)."""
    return KinematicRegressor(arm())


def plant(actuators: Actuators = ACTUATORS) -> RLEDPlant:
    """The true RLED plant."""
    return RLEDPlant(arm(), actuators, DAMPING)


def gains(**overrides: float | bool) -> SPIDGains:
    """The paper's gains, with optional overrides (e.g. ``K_I=0, allow_zero_integral=True``)."""
    values: dict[str, float | bool] = {**GAINS, **overrides}
    return SPIDGains(**values)  # type: ignore[arg-type]


def controller(
    case: int | None = 1, adapt: bool = True, **gain_overrides: float | bool
) -> SPIDController:
    """The SP-ID controller of a paper case (``None``: exact estimates)."""
    initial = exact_estimates() if case is None else estimates(case)
    return SPIDController(
        regressor(), TARGET, gains(**gain_overrides), initial, BOUNDS, adapt=adapt
    )


def initial_joints(model: ArmModel | None = None) -> np.ndarray:
    """A9: q(0) from inverse kinematics of X0 on the true model, on the branch q2 > 0.

    Closed form for a planar 2R chain whose second link ends at (a, b) in its own frame,
    refined by Newton steps on the true model's position and Jacobian.
    """
    model = arm() if model is None else model
    l1, a, b = theta_J_from_paper(0.4318, 0.4318, 0.2, 30.0)
    d = math.hypot(a, b)
    phi = math.atan2(b, a)
    r2 = float(X0 @ X0)
    beta = math.acos((r2 - l1 * l1 - d * d) / (2.0 * l1 * d))
    q = np.array(
        [
            math.atan2(X0[1], X0[0]) - math.atan2(d * math.sin(beta), l1 + d * math.cos(beta)),
            beta - phi,
        ]
    )
    for _ in range(20):
        q = q - np.linalg.solve(model.jacobian(q), model.position(q) - X0)
    if not (q[1] > 0.0 and np.linalg.norm(model.position(q) - X0) < 1e-12):
        raise RuntimeError(f"inverse kinematics of X0 failed: q = {q}")
    return q


def record_overflowing_horizon(factor: float = 10.0) -> float:
    """A horizon [s] whose case-1 record (1 kHz output) needs ``factor`` x the memory available.

    By the rule of :mod:`rled_control.results.record_size`, on this machine's available memory.
    """
    from rled_control.results.record_size import available_memory
    from rled_control.simulation.run import record_size

    available = available_memory()
    if available is None:
        raise RuntimeError("the available memory is unknown on this system")
    size = record_size(plant(), controller(1), 1.0)  # the default settings: 1 kHz output
    return factor * available.bytes / (1000.0 * size.peak_bytes_per_sample)
