r"""The rigid-link electrically-driven (RLED) plant: arm dynamics coupled to DC motors.

The plant is the paper's model (4)-(5) for an n-joint arm:

.. math::

    M(q) \ddot q + (B + C(q, \dot q)) \dot q + g(q) &= K_N I, \\
    L \dot I + R I + K_E \dot q &= u,

with state :math:`x = (q, \dot q, I) \in \mathbb{R}^{3n}` and input the armature voltages
:math:`u \in \mathbb{R}^n`. The rigid-body part (:math:`M, C, g`) is the true model held by
an :class:`~rled_control.arm.model.ArmModel` and evaluated by Pinocchio's forward dynamics; the
actuator part comes from :class:`~rled_control.plant.actuators.Actuators`; :math:`B` is the joint
viscous damping.

A controller never sees this object: it receives only the :class:`Measurement` returned by
:meth:`RLEDPlant.measure` (task position :math:`X`, :math:`q`, :math:`\dot q`, :math:`I`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement
from rled_control.plant.actuators import Actuators
from rled_control.plant.joint_stops import JointStops

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = ["Measurement", "PlantState", "RLEDPlant", "SelfSteppingPlant"]


class PlantState(NamedTuple):
    """The plant state split into its three blocks (each a fresh array of shape (n,)).

    Attributes:
        q: joint positions.  # [rad] or [m] (prismatic)
        qd: joint velocities.  # [rad/s] or [m/s]
        I: armature currents.  # [A]
    """

    q: np.ndarray
    qd: np.ndarray
    I: np.ndarray  # noqa: E741 (the paper's symbol for the currents)


def _damping_matrix(damping: ArrayLike, n: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate the damping and return it as an (n, n) matrix and, if diagonal, its diagonal."""
    try:
        b = np.array(damping, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(
            "damping", damping, f"must be a positive (n,) vector or an (n, n) matrix, n = {n}"
        ) from exc
    if b.shape == (n,):
        if not (np.all(np.isfinite(b)) and np.all(b > 0.0)):
            raise InvalidParameterError(
                "damping", damping, "diagonal entries must be positive (> 0) and finite"
            )
        entries = b.copy()
        entries.setflags(write=False)
        matrix = np.diag(b)
        matrix.setflags(write=False)
        return matrix, entries
    if b.shape == (n, n):
        if not np.all(np.isfinite(b)):
            raise InvalidParameterError("damping", damping, "entries must be finite")
        scale = float(np.max(np.abs(b))) if b.size else 0.0
        if not np.allclose(b, b.T, rtol=0.0, atol=1e-12 * max(scale, 1.0)):
            raise InvalidParameterError("damping", damping, "matrix must be symmetric")
        eigenvalues = np.linalg.eigvalsh(b)
        if not eigenvalues[0] > 0.0:
            raise InvalidParameterError(
                "damping",
                damping,
                f"matrix must be positive definite; its smallest eigenvalue is "
                f"{eigenvalues[0]:.6g}",
            )
        matrix = 0.5 * (b + b.T)
        matrix.setflags(write=False)
        off_diagonal = matrix - np.diag(np.diag(matrix))
        diagonal: np.ndarray | None = None
        if not np.any(off_diagonal):
            diagonal = np.diag(matrix).copy()
            diagonal.setflags(write=False)
        return matrix, diagonal
    raise InvalidParameterError(
        "damping",
        damping,
        f"must have shape ({n},) (diagonal) or ({n}, {n}) for an arm with n = {n} joints, "
        f"got shape {b.shape}",
    )


@runtime_checkable
class SelfSteppingPlant(Protocol):
    """A plant another engine steps between controller samples (MuJoCo's), not an ODE.

    The sampled loop hands it the held voltage for each period (:meth:`advance`) instead of
    integrating :meth:`RLEDPlant.derivative` by RK4, and records what the engine adds
    (:meth:`report`).
    """

    def begin(self, state: ArrayLike) -> None:
        """Start a run at ``state`` ``[q, q̇, I]``."""
        ...

    def advance(self, t: float, state: ArrayLike, u: ArrayLike, duration: float) -> np.ndarray:
        """The state after ``duration`` seconds with the voltage ``u`` held."""
        ...

    def report(self) -> dict[str, Any]:
        """What the engine adds to the run's record (contacts, temperatures)."""
        ...


class RLEDPlant:
    r"""The RLED arm (paper eqs. 4-5): rigid-body dynamics driven by DC motors.

    State layout: ``[q (n), qd (n), I (n)]``; input: armature voltages ``u (n,)`` [V],
    applied as given (apply a voltage limit beforehand with
    :meth:`Actuators.clip_voltage <rled_control.plant.actuators.Actuators.clip_voltage>`).

    .. math::

        \ddot q &= M(q)^{-1} \left(K_N I - B \dot q + \tau_{\mathrm{stop}}(q, \dot q)
        - C(q, \dot q) \dot q - g(q)\right) \quad \text{(Pinocchio ABA)}, \\
        \dot I &= L^{-1} \left(u - R I - K_E \dot q\right),

    with :math:`\tau_{\mathrm{stop}}` the hard stops at the joint limits
    (:mod:`rled_control.plant.joint_stops`) when ``stops`` is given, zero otherwise (the paper's
    unlimited model).

    Args:
        arm: the true arm model (kinematics and dynamics).
        actuators: the true motor parameters, one per joint (``actuators.n == arm.n``).
        damping: viscous joint damping :math:`B`, a positive (n,) diagonal or a symmetric
            positive-definite (n, n) matrix.  # [N·m·s/rad]
        stops: hard stops at the joint limits, or ``None`` for none.

    Raises:
        InvalidParameterError: ``actuators`` is not an :class:`Actuators` for ``arm.n``
            joints, ``damping`` has the wrong shape or is not positive definite, or
            ``stops`` is not a :class:`JointStops` for ``arm.n`` joints.
    """

    #: which engine computes the plant (``plant.engine`` of a scenario)
    engine: str = "pinocchio"

    def __init__(
        self,
        arm: ArmModel,
        actuators: Actuators,
        damping: ArrayLike,
        stops: JointStops | None = None,
    ) -> None:
        n = int(arm.n)
        if not isinstance(actuators, Actuators):
            raise InvalidParameterError(
                "actuators", actuators, "must be an rled_control.plant.actuators.Actuators"
            )
        if actuators.n != n:
            raise InvalidParameterError(
                "actuators",
                actuators,
                f"has {actuators.n} joints but the arm has n = {n} "
                f"(joints {tuple(arm.joint_names)})",
            )
        if stops is not None and (not isinstance(stops, JointStops) or stops.n != n):
            raise InvalidParameterError(
                "stops",
                stops,
                f"must be a rled_control.plant.joint_stops.JointStops for n = {n} joints",
            )
        self._arm = arm
        self._actuators = actuators
        self._stops = stops
        self._n = n
        self._damping, self._damping_diagonal = _damping_matrix(damping, n)
        # Per-step constants and scratch buffers for derivative().
        self._state_shape = (3 * n,)
        self._input_shape = (n,)
        self._inverse_inductance = 1.0 / actuators.inductance  # [1/H]
        self._resistance = actuators.resistance  # [Ω]
        self._back_emf = actuators.back_emf  # [V·s/rad]
        self._torque_constant = actuators.torque_constant  # [N·m/A]
        self._inductance = actuators.inductance  # [H]
        self._scratch = np.empty(n)
        self._acceleration = arm.acceleration

    @property
    def arm(self) -> ArmModel:
        """The true arm model."""
        return self._arm

    @property
    def actuators(self) -> Actuators:
        """The true actuator parameters."""
        return self._actuators

    @property
    def stops(self) -> JointStops | None:
        """The hard stops at the joint limits, or ``None`` (no limits enforced)."""
        return self._stops

    @property
    def damping(self) -> np.ndarray:
        """Viscous damping matrix :math:`B`, read-only (n, n).  # [N·m·s/rad]."""
        return self._damping

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def m(self) -> int:
        """Task-space dimension (the length of :attr:`Measurement.X`)."""
        return int(self._arm.m)

    @property
    def state_size(self) -> int:
        """Length of the state vector, 3n."""
        return 3 * self._n

    def _check(self, name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.shape != shape:
            raise InvalidParameterError(
                name, value, f"must have shape {shape} for n = {self._n} joints, got {array.shape}"
            )
        return array

    def pack_state(self, q: ArrayLike, qd: ArrayLike, I: ArrayLike) -> np.ndarray:  # noqa: E741
        """Stack joint positions, velocities and currents into a state vector.

        Args:
            q: joint positions (n,).  # [rad] or [m]
            qd: joint velocities (n,).  # [rad/s] or [m/s]
            I: armature currents (n,).  # [A]

        Returns:
            The state ``[q, qd, I]``, shape (3n,).

        Raises:
            InvalidParameterError: an argument does not have shape (n,).
        """
        shape = self._input_shape
        return np.concatenate(
            (self._check("q", q, shape), self._check("qd", qd, shape), self._check("I", I, shape))
        )

    def unpack_state(self, state: ArrayLike) -> PlantState:
        """Split a state vector into fresh copies of q, qd and I.

        Raises:
            InvalidParameterError: ``state`` does not have shape (3n,).
        """
        x = self._check("state", state, self._state_shape)
        n = self._n
        return PlantState(x[:n].copy(), x[n : 2 * n].copy(), x[2 * n :].copy())

    def derivative(self, t: float, state: ArrayLike, u: ArrayLike) -> np.ndarray:
        r"""Time derivative of the state under armature voltages ``u`` (eqs. 4-5).

        .. math::

            \frac{d}{dt}(q, \dot q, I) = \left(\dot q,\;
            \mathrm{FD}(q, \dot q, K_N I - B \dot q),\;
            L^{-1}(u - R I - K_E \dot q)\right)

        where FD is Pinocchio's forward dynamics (ABA) of the true arm, which solves
        :math:`M \ddot q + C \dot q + g = \tau`.

        Args:
            t: time (unused: the plant is time-invariant; kept for ODE-solver signatures). [s]
            state: ``[q, qd, I]``, shape (3n,).
            u: armature voltages, shape (n,), applied as given.  # [V]

        Returns:
            A new array (3n,): ``[qd, qdd, dI/dt]``.

        Raises:
            InvalidParameterError: ``state`` or ``u`` has the wrong shape.
        """
        x = np.asarray(state, dtype=float)
        voltage = np.asarray(u, dtype=float)
        if x.shape != self._state_shape:
            self._check("state", state, self._state_shape)
        if voltage.shape != self._input_shape:
            self._check("u", u, self._input_shape)
        n = self._n
        q = x[:n]
        qd = x[n : 2 * n]
        current = x[2 * n :]
        out = np.empty(3 * n)
        out[:n] = qd
        # Joint torque from the motors minus viscous damping: K_N I − B q̇. [N·m]
        tau = self._torque_constant * current
        if self._damping_diagonal is not None:
            np.multiply(self._damping_diagonal, qd, out=self._scratch)
        else:
            np.dot(self._damping, qd, out=self._scratch)
        tau -= self._scratch
        if self._stops is not None:
            stop_torque = self._stops.torque(q, qd)
            if stop_torque is not None:
                tau += stop_torque
        out[n : 2 * n] = self._acceleration(q, qd, tau)
        # dI/dt = L⁻¹ (u − R I − K_E q̇). [A/s]
        current_rate = out[2 * n :]
        np.multiply(self._resistance, current, out=current_rate)
        np.multiply(self._back_emf, qd, out=self._scratch)
        current_rate += self._scratch
        np.subtract(voltage, current_rate, out=current_rate)
        current_rate *= self._inverse_inductance
        return out

    def measure(self, state: ArrayLike) -> Measurement:
        """What a controller may see: task position X = h(q), and q, q̇, I.

        Args:
            state: ``[q, qd, I]``, shape (3n,).

        Returns:
            A :class:`Measurement` of fresh arrays (mutating it does not affect the plant).

        Raises:
            InvalidParameterError: ``state`` does not have shape (3n,).
        """
        q, qd, current = self.unpack_state(state)
        return Measurement(np.asarray(self._arm.position(q), dtype=float), q, qd, current)

    def energy(self, state: ArrayLike) -> float:
        r"""Total stored energy: kinetic + potential + magnetic (+ the stops' elastic energy).

        .. math::

            E = \tfrac12 \dot q^T M(q) \dot q + P(q) + \tfrac12 I^T L I + E_{\mathrm{stop}}(q)

        Along solutions, with :math:`K_E = K_N`,
        :math:`\dot E = u^T I - I^T R I - \dot q^T B \dot q - D_{\mathrm{stop}}` (in general
        an extra :math:`\dot q^T (K_N - K_E) I`), with :math:`D_{\mathrm{stop}} \ge 0` of
        :meth:`stop_dissipation`.

        Args:
            state: ``[q, qd, I]``, shape (3n,).

        Returns:
            The energy [J]; the potential's zero is the arm model's (only changes matter).

        Raises:
            InvalidParameterError: ``state`` does not have shape (3n,).
        """
        q, qd, current = self.unpack_state(state)
        magnetic = 0.5 * float(np.dot(self._inductance * current, current))  # [J]
        stop = 0.0 if self._stops is None else self._stops.energy(q)  # [J]
        return (
            float(self._arm.kinetic_energy(q, qd))
            + float(self._arm.potential_energy(q))
            + magnetic
            + stop
        )

    def stop_dissipation(self, state: ArrayLike) -> float:
        """D_stop ≥ 0, the power the hard stops dissipate at ``state`` [W] (0 without stops)."""
        if self._stops is None:
            return 0.0
        q, qd, _ = self.unpack_state(state)
        return self._stops.dissipation(q, qd)

    def __repr__(self) -> str:
        return (
            f"RLEDPlant(n={self._n}, joints={tuple(self._arm.joint_names)}, "
            f"tip={self._arm.tip!r}, actuators={self._actuators!r}, "
            f"damping={self._damping.tolist()!r}, stops={self._stops!r})"
        )
