r"""The closed loop linearised at its equilibrium at the target: an exact local stability test.

The paper's conditions (20), (33), (34) are sufficient and involve constants it only asserts
exist. This module gives the local counterpart, exactly: with the adaptive estimates frozen
at their initial values (:meth:`Controller.frozen
<rled_control.controllers.base.Controller.frozen>`), the closed loop of the plant (4)-(5) and
any controller is an ODE :math:`\dot x = f(x)` in the plant state :math:`(q, \dot q, I)` and
the controller's *dynamic* states :math:`\xi` (for SP-ID the filter and the integral v, z;
for the cascades also the PI loop's integral; the frozen estimates are constants, and are
recognised as the controller-state entries whose rate is exactly zero at every probe).

Its equilibrium at the target is :math:`h(q^*) = X_d`, :math:`\dot q^* = 0` (q* the true
inverse kinematics seeded at ``q_near``), with :math:`I^*` and :math:`\xi^*` solving
:math:`f = 0` there: :math:`K_N I^* = g(q^*)` and the controller at rest, e.g. for SP-ID

.. math::

    v^* = 0,\ I_d^* = \frac{R + K_D}{\hat R + K_D} I^*,\ z^* = -K_I^{-1} \hat K_N I_d^*

(from (36) and (9) at rest: :math:`u = R I^*` with the estimate errors, which is why
:math:`\tilde I^* = (\hat R - R) I_d^* / (R + K_D) \ne 0`). The equations are affine in
:math:`(I, \xi)` at fixed :math:`q^*` for the laws of this package; they are solved by
Gauss-Newton on the right-hand side itself, so any controller's rest is found the same way.

Which estimates are frozen matters (issue 22, item 6: on paper case 1 the least-damped pair
is −3.21 ± 17.6j 1/s at the initial estimates and −5.50 ± 45.5j 1/s at those a run ends
with): :func:`linearise_closed_loop` freezes them at the controller's initial state unless a
``controller_state`` is given (e.g. a run's ``final_controller_state``), and the result says
which (:attr:`LinearisedLoop.frozen_at`).

The eigenvalues of :math:`\partial f / \partial x` there decide local stability. A redundant
arm (n > m) has a manifold of equilibria (self-motions that leave X = X_d): ``n − m``
eigenvalues are zero up to round-off; they are counted apart as *marginal*, not as
instability. The Jacobian is taken by central differences of the simulation's own right-hand
side, so the test sees exactly the law that runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rled_control.arm.ik import inverse_kinematics
from rled_control.controllers.base import Controller
from rled_control.errors import InvalidParameterError, RLEDControlError
from rled_control.plant.rled_plant import RLEDPlant

__all__ = [
    "EquilibriumNotFoundError",
    "LinearisedLoop",
    "Mode",
    "closed_loop_equilibrium",
    "dynamic_states",
    "linearise_closed_loop",
]

#: Relative finite-difference step of the closed-loop Jacobian.
DIFFERENCE_STEP = 1e-6
#: |λ| below this fraction of the largest |λ| counts as zero (a self-motion direction).
ZERO_EIGENVALUE = 1e-7
#: Gauss-Newton iterations allowed for the equilibrium (one suffices for an affine rest).
EQUILIBRIUM_ITERATIONS = 10
#: Relative residual of f at which the equilibrium counts as solved [-].
EQUILIBRIUM_TOLERANCE = 1e-9
#: Random probes that tell a controller's dynamic states from its frozen estimates.
PROBES = 3

Array = np.ndarray


class EquilibriumNotFoundError(RLEDControlError, ValueError):
    """No rest of the closed loop at the target (the residual of f stays large)."""

    def __init__(self, residual: float, reason: str = "") -> None:
        self.residual = residual
        self.reason = reason or (f"the residual of the right-hand side stays at {residual:.3g}")
        super().__init__(f"no equilibrium of the closed loop at the target: {self.reason}")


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
        controller: the controller's name.
        state: the equilibrium, the plant's (q, q̇, I) then the whole controller state
            (3n + state_size,).
        dynamic: indices (into the controller state) of the states linearised; the others
            are frozen estimates, held at their values.
        jacobian: ∂f/∂x over (q, q̇, I) and the dynamic states (3n + k, 3n + k).
        modes: every non-marginal mode, slowest first.
        marginal: number of eigenvalues counted as zero (self-motions, n − m expected).
        stable: every non-marginal mode decays (rate > 0).
        frozen_at: where the estimates were frozen, in words (``"initial estimates"`` or
            what the caller said of its ``controller_state``).
    """

    controller: str
    state: np.ndarray
    dynamic: tuple[int, ...]
    jacobian: np.ndarray
    modes: tuple[Mode, ...]
    marginal: int
    stable: bool
    frozen_at: str = "initial estimates"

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


def _controller_rhs(
    plant: RLEDPlant, controller: Controller, limited: bool = True
) -> Callable[[Array, Array], Array]:
    """(x_plant, x_controller) -> (ẋ_plant, ẋ_controller), the simulation's right-hand side.

    With ``limited`` false the voltage is not clipped to the supply (the rest is solved for
    without the clip, whose zero slope would stall Gauss-Newton, and checked against it).
    """
    limit = plant.actuators.voltage_limit
    clip = None if limit is None or not limited else plant.actuators.clip_voltage

    def rhs(xp: Array, xc: Array) -> Array:
        out = controller.step(plant.measure(xp), xc)
        voltage = out.voltage if clip is None else clip(out.voltage)
        return np.concatenate((plant.derivative(0.0, xp, voltage), out.state_derivative))

    return rhs


def dynamic_states(
    plant: RLEDPlant,
    controller: Controller,
    seed: int = 0,
    controller_state: np.ndarray | None = None,
) -> tuple[int, ...]:
    """The controller-state entries whose rate is not identically zero (not frozen estimates).

    Probed at :data:`PROBES` seeded random plant states near rest and controller states near
    ``controller_state`` (default the initial one): an entry whose rate is exactly 0.0 at
    every probe is a constant.
    """
    rng = np.random.default_rng(seed)
    rhs = _controller_rhs(plant, controller)
    n = plant.n
    base = controller.initial_state() if controller_state is None else controller_state
    moving = np.zeros(base.size, dtype=bool)
    for _ in range(PROBES):
        xp = plant.pack_state(
            rng.uniform(-1.0, 1.0, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-1.0, 1.0, n)
        )
        xc = base + 0.01 * rng.normal(size=base.size) * np.maximum(np.abs(base), 1.0)
        moving |= rhs(xp, xc)[plant.state_size :] != 0.0
    return tuple(int(k) for k in np.flatnonzero(moving))


def _rest_target(plant: RLEDPlant, controller: Controller, q_near: ArrayLike) -> Array:
    arm = plant.arm
    solution = inverse_kinematics(arm, controller.target, seed=np.asarray(q_near, dtype=float))
    if not solution.converged:
        raise InvalidParameterError(
            "target",
            controller.target.tolist(),
            f"is not reachable on the true model (closest {solution.residual:.3g} m)",
        )
    return np.asarray(solution.q, dtype=float)


def closed_loop_equilibrium(
    plant: RLEDPlant,
    controller: Controller,
    q_near: ArrayLike,
    dynamic: tuple[int, ...] | None = None,
    controller_state: np.ndarray | None = None,
) -> np.ndarray:
    """The rest (q*, 0, I*, controller state*) at the target nearest ``q_near`` (module docs).

    Args:
        plant: the true plant.
        controller: the (frozen) controller.
        q_near: the inverse-kinematics seed for q*.
        dynamic: the controller states to solve for (default :func:`dynamic_states`); the
            others keep their values in ``controller_state``.
        controller_state: the controller state whose frozen estimates the rest uses
            (default the initial state).

    Raises:
        InvalidParameterError: the target is not reachable on the true model.
        EquilibriumNotFoundError: Gauss-Newton leaves a residual above the tolerance.
    """
    n = plant.n
    q = _rest_target(plant, controller, q_near)
    free = np.array(dynamic_states(plant, controller) if dynamic is None else dynamic, dtype=int)
    rhs = _controller_rhs(plant, controller, limited=False)
    base = (
        controller.initial_state()
        if controller_state is None
        else np.array(controller_state, dtype=float)
    )
    current = plant.arm.gravity_torque(q) / plant.actuators.torque_constant  # K_N I = g(q*)
    unknowns = np.concatenate((current, base[free]))
    rows = np.concatenate((np.arange(n, 3 * n), 3 * n + free))  # q̈, İ, the dynamic rates

    def residual(w: Array) -> Array:
        xc = base.copy()
        xc[free] = w[n:]
        return rhs(plant.pack_state(q, np.zeros(n), w[:n]), xc)[rows]

    scale = np.maximum(np.abs(unknowns), 1.0)
    value = residual(unknowns)
    size = float(np.max(np.abs(value))) if value.size else 0.0
    reference = max(size, 1.0)
    for _ in range(EQUILIBRIUM_ITERATIONS):
        if size <= EQUILIBRIUM_TOLERANCE * reference:
            break
        jacobian = np.empty((rows.size, unknowns.size))
        for k in range(unknowns.size):
            h = DIFFERENCE_STEP * scale[k]
            up, down = unknowns.copy(), unknowns.copy()
            up[k] += h
            down[k] -= h
            jacobian[:, k] = (residual(up) - residual(down)) / (2.0 * h)
        unknowns = unknowns - np.linalg.lstsq(jacobian, value, rcond=None)[0]
        value = residual(unknowns)
        size = float(np.max(np.abs(value)))
    if size > EQUILIBRIUM_TOLERANCE * reference:
        raise EquilibriumNotFoundError(size)
    xc = base.copy()
    xc[free] = unknowns[n:]
    state = np.concatenate((q, np.zeros(n), unknowns[:n], xc))
    limit = plant.actuators.voltage_limit
    if limit is not None:
        voltage = controller.step(plant.measure(state[: plant.state_size]), xc).voltage
        if np.any(np.abs(voltage) > limit):
            raise EquilibriumNotFoundError(
                size, f"its rest needs u = {np.round(voltage, 3).tolist()} V, beyond the supply"
            )
    return state


def linearise_closed_loop(
    plant: RLEDPlant,
    controller: Controller,
    q_near: ArrayLike,
    controller_state: ArrayLike | None = None,
    frozen_at: str | None = None,
) -> LinearisedLoop:
    """Linearise the closed loop at its equilibrium at the target (module docstring).

    Args:
        plant: the true plant.
        controller: any controller; its :meth:`~Controller.frozen` law is linearised (the
            estimates held at their initial values, or at those of ``controller_state``).
        q_near: a configuration near the equilibrium wanted (the IK seed for q*).
        controller_state: a controller state (state_size,) whose estimates to freeze, e.g.
            a run's ``final_controller_state``; default the initial state.
        frozen_at: how the result names that point (default ``"initial estimates"``, or
            ``"the given controller state"``).

    Returns:
        The :class:`LinearisedLoop`.

    Raises:
        InvalidParameterError: the controller's joints differ from the plant's, or the target
            is not reachable.
        EquilibriumNotFoundError: no rest of the frozen loop at the target.
    """
    frozen = controller.frozen()
    given = None
    if controller_state is not None:
        given = np.array(controller_state, dtype=float)
        if given.shape != (frozen.state_size,) or not np.all(np.isfinite(given)):
            raise InvalidParameterError(
                "controller_state",
                given.shape,
                f"must be {frozen.state_size} finite values (the controller state)",
            )
    label = frozen_at or ("initial estimates" if given is None else "the given controller state")
    try:
        dynamic = dynamic_states(plant, frozen, controller_state=given)
    except (ValueError, IndexError) as error:
        if isinstance(error, RLEDControlError):
            raise
        raise InvalidParameterError(
            "controller", controller, f"must be a controller for the plant's n = {plant.n} joints"
        ) from error
    state = closed_loop_equilibrium(plant, frozen, q_near, dynamic, controller_state=given)
    split = plant.state_size
    rhs = _controller_rhs(plant, frozen)
    columns = np.concatenate((np.arange(split), split + np.array(dynamic, dtype=int)))
    point = state[columns]

    def reduced(x: Array) -> Array:
        full = state.copy()
        full[columns] = x
        return rhs(full[:split], full[split:])[columns]

    size = point.size
    jacobian = np.empty((size, size))
    scale = np.maximum(np.abs(point), 1.0)
    for k in range(size):
        h = DIFFERENCE_STEP * scale[k]
        up, down = point.copy(), point.copy()
        up[k] += h
        down[k] -= h
        jacobian[:, k] = (reduced(up) - reduced(down)) / (2.0 * h)
    eigenvalues = np.linalg.eigvals(jacobian)
    largest = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
    zero = np.abs(eigenvalues) <= ZERO_EIGENVALUE * max(largest, 1.0)
    modes = sorted((Mode.of(value) for value in eigenvalues[~zero]), key=lambda m: m.rate)
    stable = all(mode.rate > 0.0 and math.isfinite(mode.rate) for mode in modes)
    return LinearisedLoop(
        controller=controller.name or type(controller).__name__,
        state=state,
        dynamic=dynamic,
        jacobian=jacobian,
        modes=tuple(modes),
        marginal=int(zero.sum()),
        stable=stable,
        frozen_at=label,
    )
