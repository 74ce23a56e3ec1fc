r"""The controller protocol every closed-loop controller of rled-control follows.

A controller is an immutable description (gains, target, estimates' bounds) plus a state
vector that the simulation owns and integrates. At each evaluation the controller sees only a
:class:`~rled_control.plant.Measurement` and its own state, and returns the armature voltage
together with the time derivative of its state:

.. math::

    u = \kappa(y_{\text{meas}}, \xi), \qquad \dot\xi = f(y_{\text{meas}}, \xi).

In continuous-time simulation ξ is integrated with the plant in one ODE; a sampled-data
(digital) controller advances it once per sample with :meth:`Controller.advance`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Protocol

import numpy as np

from rled_control.plant import Measurement


class ControllerOutput(Protocol):
    """What :meth:`Controller.step` returns (at least these fields)."""

    @property
    def voltage(self) -> np.ndarray:
        """Armature voltages u (n,) [V], before any actuator voltage limit."""

    @property
    def state_derivative(self) -> np.ndarray:
        """Time derivative of the controller state (state_size,)."""

    @property
    def desired_current(self) -> np.ndarray:
        """The current the controller asks for, I_d (n,) [A]."""

    @property
    def error(self) -> np.ndarray:
        """Task-space regulation error e = X − X_d (m,) [m]."""


class Controller(ABC):
    """Base class: a controller with an explicit state vector."""

    @property
    @abstractmethod
    def state_size(self) -> int:
        """Length of the controller state vector."""

    @abstractmethod
    def initial_state(self) -> np.ndarray:
        """The controller state at t = 0 (a fresh array of shape (state_size,))."""

    @abstractmethod
    def step(self, measurement: Measurement, state: np.ndarray) -> ControllerOutput:
        """Evaluate the control law on a measurement and the current controller state."""

    @abstractmethod
    def unpack_state(self, state: np.ndarray) -> Any:
        """Split a state vector into named blocks (a NamedTuple)."""

    def evaluate_many(
        self,
        X: np.ndarray,  # noqa: N803 (paper symbol)
        q: np.ndarray,
        qd: np.ndarray,
        I: np.ndarray,  # noqa: E741, N803
        states: np.ndarray,
    ) -> Any:
        """:meth:`step` on a batch of N samples; fields gain a leading batch axis.

        The default loops over :meth:`step` (whose output must be a NamedTuple); controllers
        may override it with a vectorised form.
        """
        outputs = [
            self.step(Measurement(X[i], q[i], qd[i], I[i]), states[i]) for i in range(len(states))
        ]
        first = outputs[0]
        return type(first)(*(np.array(values) for values in zip(*outputs, strict=True)))

    def unpack_state_many(self, states: np.ndarray) -> Any:
        """:meth:`unpack_state` on a batch (N, state_size): each block gains a batch axis."""
        blocks = [self.unpack_state(state) for state in states]
        first = blocks[0]
        return type(first)(*(np.array(values) for values in zip(*blocks, strict=True)))

    def estimates_many(self, states: np.ndarray) -> Any:
        """The estimates the controller uses for a batch of states (default: the raw blocks)."""
        return self.unpack_state_many(states)

    def advance(self, state: np.ndarray, state_derivative: np.ndarray, dt: float) -> np.ndarray:
        r"""Advance the state by one sample period of a digital controller (forward Euler).

        .. math::

            \xi_{k+1} = \xi_k + \Delta t\, \dot\xi_k

        Args:
            state: the state ξ_k (state_size,).
            state_derivative: ξ̇_k from :meth:`step`.
            dt: sample period [s].

        Returns:
            A new array ξ_{k+1}.
        """
        return state + dt * state_derivative
