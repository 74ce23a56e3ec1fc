r"""A conventional PI current loop, and the cascade that puts a desired current in front of it.

The baselines design a desired current :math:`I_d` for the rigid arm (a torque-level law),
as if the motors produced it at once, and leave the electrical dynamics (5),
:math:`L\dot I + R I + K_E \dot q = u`, to a PI loop on the current error:

.. math::

    u = K_{Pc}\,(I_d - I) + K_{Ic}\,\xi + \hat K_E\,\dot q, \qquad \dot\xi = I_d - I,

with diagonal :math:`K_{Pc}, K_{Ic}` and the back-EMF estimate :math:`\hat K_E` fed forward.

**Tuning rule** (:meth:`PICurrentLoop.tuned`), from the estimates :math:`\hat L, \hat R` and a
bandwidth :math:`\omega_c` per joint:

.. math::

    K_{Pc} = \omega_c \hat L, \qquad K_{Ic} = \omega_c \hat R .

With :math:`\hat K_E = K_E` the loop's open-loop transfer is
:math:`(K_{Pc} s + K_{Ic}) / (s (L s + R)) = \omega_c (\hat L s + \hat R) / (s (L s + R))`: with
exact estimates the PI zero :math:`\hat R / \hat L` cancels the motor's pole :math:`R / L`,
and the closed loop is the first-order lag :math:`I / I_d = \omega_c / (s + \omega_c)` (the
usual pole-cancelling, or internal-model, tuning of a current loop). With wrong estimates
the zero misses the pole and the closed loop is
:math:`(K_{Pc} s + K_{Ic}) / (L s^2 + (R + K_{Pc}) s + K_{Ic})`.

**The bandwidth the comparisons give it** (:func:`spid_equivalent_bandwidth`):
:math:`\omega_c = (\hat R + K_D) / \hat L`, the bandwidth SP-ID's own current feedback
:math:`K_D` has on the same estimates (its error equation (42) with exact estimates is
:math:`L\dot{\tilde I} + (R + K_D)\tilde I = \dots`), so that :math:`K_{Pc} = \hat R + K_D`: the
same proportional action on the current error, plus the integral SP-ID replaces by its
feed-forward terms and adaptation.

The loop has no anti-windup: it is the textbook loop, and the paper's plant has no voltage
limit; with a supply limit the integral can wind up (the comparison's tables show the
voltage-saturated fraction).

:class:`CurrentLoopCascade` is the controller shape every baseline shares: a desired-current
law (the subclass) followed by this loop, with ξ as the last block of the state.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import Controller
from rled_control.controllers.parts.parameters import diagonal_gain, sized, vector
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

#: The arguments of :meth:`PICurrentLoop.tuned`, for its messages.
_TUNED = ("bandwidth", "inductance", "resistance", "back_emf")

__all__ = [
    "CascadeOutput",
    "CurrentLoopCascade",
    "PICurrentLoop",
    "spid_equivalent_bandwidth",
]


def spid_equivalent_bandwidth(
    inductance: ArrayLike, resistance: ArrayLike, current_gain: ArrayLike
) -> np.ndarray:
    r"""ω_c = (R̂ + K_D) / L̂ per joint [1/s]: SP-ID's current-loop bandwidth on its estimates.

    Args:
        inductance: L̂ (n,). [H]
        resistance: R̂ (n,). [Ω]
        current_gain: SP-ID's K_D (eq. 36), (n,) or a scalar. [V/A]
    """
    L_hat = np.asarray(inductance, dtype=float)
    return np.asarray((np.asarray(resistance, dtype=float) + current_gain) / L_hat, dtype=float)


@dataclass(frozen=True, eq=False)
class PICurrentLoop:
    r"""The PI current loop :math:`u = K_{Pc}(I_d - I) + K_{Ic}\xi + \hat K_E \dot q`.

    Attributes:
        proportional: :math:`K_{Pc}` (n,). [V/A]
        integral: :math:`K_{Ic}` (n,). [V/(A·s)]
        back_emf: :math:`\hat K_E` fed forward (n,). [V·s/rad]
        bandwidth: the :math:`\omega_c` it was tuned for by :meth:`tuned` (n,), or ``None``
            for gains given directly. [1/s]

    Raises:
        InvalidParameterError: a gain not positive and finite, or the sizes differ.
    """

    proportional: np.ndarray
    integral: np.ndarray
    back_emf: np.ndarray
    bandwidth: np.ndarray | None = None

    def __post_init__(self) -> None:
        proportional = diagonal_gain("proportional", self.proportional)
        n = proportional.size
        what = f"n = {n} joints, as proportional"
        object.__setattr__(self, "proportional", sized("proportional", proportional, n, what))
        for name in ("integral", "back_emf", "bandwidth"):
            value = getattr(self, name)
            if value is None and name == "bandwidth":
                continue
            object.__setattr__(self, name, sized(name, diagonal_gain(name, value), n, what))

    @classmethod
    def tuned(
        cls,
        bandwidth: ArrayLike,
        inductance: ArrayLike,
        resistance: ArrayLike,
        back_emf: ArrayLike,
    ) -> PICurrentLoop:
        r"""The loop by the rule :math:`K_{Pc} = \omega_c \hat L`, :math:`K_{Ic} = \omega_c \hat R`.

        Args:
            bandwidth: ω_c, a scalar or (n,). [1/s]
            inductance: L̂ (n,). [H]
            resistance: R̂ (n,). [Ω]
            back_emf: K̂_E (n,). [V·s/rad]

        Raises:
            InvalidParameterError: a value not positive and finite (named), or sizes differ.
        """
        values = (bandwidth, inductance, resistance, back_emf)
        sizes = [np.size(vector(name, value)) for name, value in zip(_TUNED, values, strict=True)]
        n = int(max(sizes))
        what = f"n = {n} joints"
        omega = sized("bandwidth", diagonal_gain("bandwidth", bandwidth), n, what)
        L_hat = sized("inductance", diagonal_gain("inductance", inductance), n, what)
        R_hat = sized("resistance", diagonal_gain("resistance", resistance), n, what)
        K_E = sized("back_emf", diagonal_gain("back_emf", back_emf), n, what)
        return cls(omega * L_hat, omega * R_hat, K_E, bandwidth=omega)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.proportional.size)

    def voltage(
        self,
        desired_current: np.ndarray,
        current: np.ndarray,
        qd: np.ndarray,
        integral: np.ndarray,
    ) -> np.ndarray:
        """U = K_Pc (I_d − I) + K_Ic ξ + K̂_E q̇ [V], for (n,) or batched (N, n) arrays."""
        return self.proportional * (desired_current - current) + (
            self.integral * integral + self.back_emf * qd
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able gains (and the bandwidth when tuned)."""
        data: dict[str, Any] = {
            "proportional": self.proportional.tolist(),
            "integral": self.integral.tolist(),
            "back_emf": self.back_emf.tolist(),
        }
        if self.bandwidth is not None:
            data["bandwidth"] = self.bandwidth.tolist()
        return data


class CascadeOutput(NamedTuple):
    """One evaluation of a baseline: its desired current and the PI loop's voltage.

    Attributes:
        voltage: u (n,), before any voltage limit. [V]
        state_derivative: time derivative of the controller state (state_size,).
        desired_current: I_d (n,). [A]
        error: e = X − X_d (m,). [m]
    """

    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    error: np.ndarray


class CurrentLoopCascade(Controller):
    """A desired-current law followed by the :class:`PICurrentLoop` (the baselines' shape).

    The state is the law's own blocks (:meth:`law_state_size` entries) followed by ξ (n,).
    A subclass gives the law (:meth:`desired_current`, :meth:`desired_current_many`), its
    initial state and its description; this class adds the loop.

    Args:
        current_loop: the PI loop (its n is the arm's).
        target: X_d (m,). [m]
        law_state: the law's initial state (its blocks before ξ).
    """

    def __init__(self, current_loop: PICurrentLoop, target: np.ndarray, law_state: np.ndarray):
        if not isinstance(current_loop, PICurrentLoop):
            raise InvalidParameterError(
                "current_loop", current_loop, "must be a rled_control.controllers.PICurrentLoop"
            )
        self._loop = current_loop
        self._cascade_target = target
        self._law_size = int(law_state.size)
        self._loop_n = current_loop.n
        initial = np.concatenate((law_state, np.zeros(current_loop.n)))
        initial.setflags(write=False)
        self._cascade_initial = initial

    @abstractmethod
    def desired_current(
        self, measurement: Measurement, state: np.ndarray, derivative: np.ndarray
    ) -> np.ndarray:
        """I_d (n,) at a measurement; write the law's state rates into ``derivative``."""

    @abstractmethod
    def desired_current_many(
        self,
        X: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        states: np.ndarray,  # noqa: N803
    ) -> tuple[np.ndarray, np.ndarray]:
        """I_d (N, n) and the law's state rates (N, law_state_size) for a batch."""

    # ------------------------------------------------------------------------------ state

    @property
    def current_loop(self) -> PICurrentLoop:
        """The PI current loop."""
        return self._loop

    @property
    def target(self) -> np.ndarray:
        """X_d (m,), read-only [m]."""
        return self._cascade_target

    @property
    def law_state_size(self) -> int:
        """Entries of the state before ξ."""
        return self._law_size

    @property
    def state_size(self) -> int:
        """The law's blocks plus ξ (n)."""
        return self._law_size + self._loop_n

    def initial_state(self) -> np.ndarray:
        """The law's initial blocks, then ξ = 0."""
        return self._cascade_initial.copy()

    # ---------------------------------------------------------------------------- the law

    def step(self, measurement: Measurement, state: np.ndarray) -> CascadeOutput:
        """I_d from the law, then u = K_Pc (I_d − I) + K_Ic ξ + K̂_E q̇ and ξ̇ = I_d − I.

        Raises:
            InvalidParameterError: ``state`` has the wrong shape.
        """
        x = state
        if x.shape != self._cascade_initial.shape:
            raise InvalidParameterError(
                "state", state, f"controller state must have shape ({self.state_size},)"
            )
        derivative = np.empty(x.size)
        I_d = self.desired_current(measurement, x, derivative)
        integral = x[self._law_size :]
        derivative[self._law_size :] = I_d - measurement.I  # ξ̇ = I_d − I
        u = self._loop.voltage(I_d, measurement.I, measurement.qd, integral)
        return CascadeOutput(u, derivative, I_d, measurement.X - self._cascade_target)

    def evaluate_many(
        self,
        X: ArrayLike,  # noqa: N803 (paper symbol)
        q: ArrayLike,
        qd: ArrayLike,
        I: ArrayLike,  # noqa: E741, N803
        states: ArrayLike,
    ) -> CascadeOutput:
        """:meth:`step` on a batch of N samples, written plainly (fields gain a batch axis)."""
        X = np.asarray(X, dtype=float)
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        current = np.asarray(I, dtype=float)
        x = np.asarray(states, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.state_size:
            raise InvalidParameterError(
                "states", x.shape, f"must have shape (N, {self.state_size})"
            )
        I_d, law_rates = self.desired_current_many(X, q, qd, x)
        integral = x[:, self._law_size :]
        u = self._loop.voltage(I_d, current, qd, integral)
        derivative = np.concatenate((law_rates, I_d - current), axis=1)
        return CascadeOutput(u, derivative, I_d, X - self._cascade_target)
