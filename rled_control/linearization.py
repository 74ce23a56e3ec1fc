r"""The closed loop linearised at its equilibrium at the target: an exact local stability test.

The paper's conditions (20), (33), (34) are sufficient and involve constants it only asserts
exist. This module gives the local counterpart, exactly: with the adaptive estimates frozen at
given values, the closed loop of the plant (4)-(5) and the SP-ID law (9)-(11), (36) is an ODE
:math:`\dot x = f(x)` in the plant state :math:`(q, \dot q, I)` and the controller's filter
and integrator :math:`(v, z)`. Its equilibrium at the target is

.. math::

    h(q^*) = X_d,\ \dot q^* = 0,\ v^* = 0,\ K_N I^* = g(q^*),\
    I_d^* = \frac{R + K_D}{\hat R + K_D} I^*,\ z^* = -K_I^{-1} \hat K_N I_d^*

(the last two from (36) and (9) at rest: :math:`u = R I^*` with the estimate errors, which is
why :math:`\tilde I^* = (\hat R - R) I_d^* / (R + K_D) \ne 0`). The eigenvalues of
:math:`\partial f / \partial x` there decide local stability. A redundant arm (n > m) has a
manifold of equilibria (self-motions that leave X = X_d): ``n − m`` eigenvalues are zero up to
round-off; they are counted apart as *marginal*, not as instability.

The Jacobian is taken by central differences of the simulation's own right-hand side, so the
test sees exactly the law that runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.spid import SPIDController
from rled_control.errors import InvalidParameterError
from rled_control.ik import inverse_kinematics
from rled_control.plant import RLEDPlant

__all__ = ["LinearisedLoop", "Mode", "closed_loop_equilibrium", "linearise_closed_loop"]

#: Relative finite-difference step of the closed-loop Jacobian.
DIFFERENCE_STEP = 1e-6
#: |λ| below this fraction of the largest |λ| counts as zero (a self-motion direction).
ZERO_EIGENVALUE = 1e-7


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the linearised closed loop.

    Attributes:
        eigenvalue: λ (complex). [1/s]
        rate: −Re λ, the decay rate (negative: growing). [1/s]
        frequency: |Im λ|. [rad/s]
        damping: ζ = −Re λ / |λ| (1 for a real stable mode, < 0 for an unstable one).
    """

    eigenvalue: complex
    rate: float
    frequency: float
    damping: float

    @classmethod
    def of(cls, eigenvalue: complex) -> Mode:
        """The mode of one eigenvalue."""
        magnitude = abs(eigenvalue)
        return cls(
            eigenvalue=complex(eigenvalue),
            rate=float(-eigenvalue.real),
            frequency=float(abs(eigenvalue.imag)),
            damping=float(-eigenvalue.real / magnitude) if magnitude > 0 else 1.0,
        )


@dataclass(frozen=True)
class LinearisedLoop:
    """The closed loop linearised at its equilibrium (module docstring).

    Attributes:
        state: the equilibrium (q, q̇, I, v, z) (5n,).
        jacobian: ∂f/∂x there (5n, 5n).
        modes: every non-marginal mode, slowest first.
        marginal: number of eigenvalues counted as zero (self-motions, n − m expected).
        stable: every non-marginal mode decays (rate > 0).
    """

    state: np.ndarray
    jacobian: np.ndarray
    modes: tuple[Mode, ...]
    marginal: int
    stable: bool

    @property
    def slowest(self) -> Mode:
        """The mode with the smallest decay rate."""
        return self.modes[0]

    @property
    def fastest(self) -> Mode:
        """The mode with the largest |λ|."""
        return max(self.modes, key=lambda mode: abs(mode.eigenvalue))

    @property
    def least_damped(self) -> Mode:
        """The mode with the smallest damping ratio ζ."""
        return min(self.modes, key=lambda mode: mode.damping)


def _frozen(controller: SPIDController) -> SPIDController:
    """The same law with every adaptation rate zero (estimates frozen at their initial values)."""
    return SPIDController(
        controller.regressor,
        controller.target,
        controller.gains,
        controller.initial_estimates,
        controller.bounds,
        saturation=controller.saturation,
        adapt=False,
        limit_avoidance=controller.limit_avoidance,
    )


def _right_hand_side(plant: RLEDPlant, controller: SPIDController, q_goal: np.ndarray):  # type: ignore[no-untyped-def]
    """f(x) on x = (q, q̇, I, v, z) with the estimates frozen at the controller's initial ones."""
    n = plant.n
    base = controller.initial_state()
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage
    del q_goal

    def rhs(x: np.ndarray) -> np.ndarray:
        xp = x[: 3 * n]
        xc = base.copy()
        xc[: 2 * n] = x[3 * n :]
        out = controller.step(plant.measure(xp), xc)
        voltage = out.voltage if clip is None else clip(out.voltage)
        return np.concatenate((plant.derivative(0.0, xp, voltage), out.state_derivative[: 2 * n]))

    return rhs


def closed_loop_equilibrium(
    plant: RLEDPlant, controller: SPIDController, q_near: ArrayLike
) -> np.ndarray:
    """The equilibrium (q*, 0, I*, 0, z*) at the target nearest ``q_near`` (module docstring).

    Raises:
        InvalidParameterError: the target is not reachable on the true model, or the
            controller's sizes do not match the plant.
    """
    n = plant.n
    if controller.n != n:
        raise InvalidParameterError("controller", controller, f"must have n = {n} joints")
    arm = plant.arm
    solution = inverse_kinematics(arm, controller.target, seed=np.asarray(q_near, dtype=float))
    if not solution.converged:
        raise InvalidParameterError(
            "target",
            controller.target.tolist(),
            f"is not reachable on the true model (closest {solution.residual:.3g} m)",
        )
    q = solution.q
    actuators = plant.actuators
    estimates = controller.initial_estimates
    current = arm.gravity_torque(q) / actuators.torque_constant
    gains = controller.gains
    K_D = np.broadcast_to(np.asarray(gains.K_D, dtype=float), (n,))
    K_I = np.broadcast_to(np.asarray(gains.K_I, dtype=float), (n,))
    R_hat = np.broadcast_to(np.asarray(estimates.theta_R, dtype=float), (n,))
    theta_K = np.broadcast_to(np.asarray(estimates.theta_K, dtype=float), (n,))
    desired = (actuators.resistance + K_D) * current / (R_hat + K_D)
    z = -theta_K * desired / K_I
    return np.concatenate((q, np.zeros(n), current, np.zeros(n), z))


def linearise_closed_loop(
    plant: RLEDPlant, controller: SPIDController, q_near: ArrayLike
) -> LinearisedLoop:
    """Linearise the closed loop at its equilibrium at the target (module docstring).

    Args:
        plant: the true plant.
        controller: the SP-ID controller; its *initial* estimates are the frozen ones.
        q_near: a configuration near the equilibrium wanted (the IK seed for q*).

    Returns:
        The :class:`LinearisedLoop`.
    """
    frozen = _frozen(controller)
    state = closed_loop_equilibrium(plant, frozen, q_near)
    rhs = _right_hand_side(plant, frozen, state[: plant.n])
    size = state.size
    jacobian = np.empty((size, size))
    scale = np.maximum(np.abs(state), 1.0)
    for k in range(size):
        h = DIFFERENCE_STEP * scale[k]
        up, down = state.copy(), state.copy()
        up[k] += h
        down[k] -= h
        jacobian[:, k] = (rhs(up) - rhs(down)) / (2.0 * h)
    eigenvalues = np.linalg.eigvals(jacobian)
    largest = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
    zero = np.abs(eigenvalues) <= ZERO_EIGENVALUE * max(largest, 1.0)
    modes = sorted((Mode.of(value) for value in eigenvalues[~zero]), key=lambda m: m.rate)
    stable = all(mode.rate > 0.0 and math.isfinite(mode.rate) for mode in modes)
    return LinearisedLoop(
        state=state, jacobian=jacobian, modes=tuple(modes), marginal=int(zero.sum()), stable=stable
    )
