"""A controller that wraps an SP-ID controller, for tests and benchmarks that watch or extend it.

:class:`WrappedController` forwards everything to the SP-ID controller it holds; a subclass
overrides :meth:`step` (to record what the controller sees, or to add a term to its rates).
It has no ``believed_velocity``: a camera that predicts needs a subclass that adds it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rled_control.controllers.base import Controller, EstimateInfo
from rled_control.controllers.spid.law import SPIDController
from rled_control.measurement import Measurement


class WrappedController(Controller):
    """Forwards target, estimates, state layout, step and advance to ``inner``.

    Args:
        inner: the SP-ID controller.
    """

    def __init__(self, inner: SPIDController) -> None:
        self.inner = inner

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The inner controller's kinematic parameter names."""
        return self.inner.parameter_names

    @property
    def target(self) -> np.ndarray:
        """The inner controller's target X_d (m,) [m]."""
        return self.inner.target

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """The inner controller's estimates."""
        return self.inner.estimate_info

    @property
    def state_size(self) -> int:
        """The inner controller's state size."""
        return self.inner.state_size

    def initial_state(self) -> np.ndarray:
        """The inner controller's initial state."""
        return self.inner.initial_state()

    def unpack_state(self, state: np.ndarray) -> Any:
        """The inner controller's state blocks."""
        return self.inner.unpack_state(state)

    def estimates_many(self, states: np.ndarray) -> Any:
        """The inner controller's estimates of a batch of states."""
        return self.inner.estimates_many(states)

    def advance(self, state: np.ndarray, state_derivative: np.ndarray, dt: float) -> np.ndarray:
        """The inner controller's forward-Euler step."""
        return self.inner.advance(state, state_derivative, dt)

    def step(self, measurement: Measurement, state: np.ndarray) -> Any:
        """The inner controller's law."""
        return self.inner.step(measurement, state)
