r"""The base of your own controller: a desired-current law, then the toolkit's PI current loop.

Most task-space laws for an electrically driven arm are written at the torque level: a
desired torque :math:`\tau_d`, hence a desired current :math:`I_d = \hat K_N^{-1}\tau_d`, left
to a current loop. :class:`CascadeController` is that shape with the loop done: you write the
law, it adds the PI current loop of :mod:`rled_control.controllers.parts.current_loop`,

.. math::

    u = K_{Pc}(I_d - I) + K_{Ic}\,\xi + \hat K_E\,\dot q, \qquad \dot\xi = I_d - I,

tuned from the initial estimates :math:`\hat L, \hat R, \hat K_E` (:math:`K_{Pc} = \omega_c
\hat L`, :math:`K_{Ic} = \omega_c \hat R`).

**The contract** (what a subclass writes; ``examples/task_space_pd.py`` is a whole one):

* ``name``: the class attribute, the controller's registered name (``"task_space_pd"``);
* :meth:`CascadeController.law` ``(measurement, law_state) -> (I_d, law_rate)``: called at
  every evaluation of the closed loop with the :class:`~rled_control.measurement.Measurement`
  (``X`` the measured tip (m,), ``q``, ``qd``, ``I`` (n,)) and the law's own state (a
  read-only view of the first :attr:`~CascadeController.law_state_size` entries of the
  controller state). It returns the desired current :math:`I_d` (n,) [A] and the time
  derivative of the law's state (the same size; ``np.zeros(0)`` for a law without state).
  The simulation integrates that rate (with the plant in one ODE, or by forward Euler in
  sampled mode); the law must not keep state of its own between calls;
* :meth:`CascadeController.initial_law_state` (optional): the law's state at t = 0 (default:
  none, ``np.zeros(0)``).

What the law may read (the controller never sees the true arm): :attr:`~CascadeController.gains`
(its gains by name, as its section gives them: per-joint gains are (n,) arrays, per-task-axis
ones (m,)), :attr:`~CascadeController.theta_J` (its kinematic estimate θ̂_J),
:attr:`~CascadeController.theta_K` (its torque-constant estimate K̂_N, diagonal),
:meth:`~CascadeController.jacobian` (the *estimated* Jacobian Ĵ(q, θ̂_J)),
:meth:`~CascadeController.believed_position` (h(q, θ̂_J)), :meth:`~CascadeController.error`
(e = X − X_d), :attr:`~CascadeController.saturation` (s(e), tanh unless the section says
otherwise), :attr:`~CascadeController.target`, :attr:`~CascadeController.regressor`,
:attr:`~CascadeController.n` and :attr:`~CascadeController.m`.

What it gets for free: the state ``[law state, ξ]``; the record's estimates θ̂_J and θ̂_K
(:class:`~rled_control.controllers.base.EstimateInfo`, held at their initial values), so a
run's summary, figures and playback show the estimate the law used; its settings in the
record; :meth:`~CascadeController.frozen` (itself: nothing adapts), so ``rled-control check``'s
linearised test runs on it. A law that adapts an estimate in its own state overrides
:attr:`~rled_control.controllers.base.Controller.estimate_info`,
:meth:`~rled_control.controllers.base.Controller.estimates_many` and
:meth:`~rled_control.controllers.base.Controller.frozen`.

The scenario side (section, resolution, the rule from SP-ID, registration) is
:mod:`rled_control.controllers.cascade_base_config`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import EstimateInfo
from rled_control.controllers.parts.current_loop import CurrentLoopCascade, PICurrentLoop
from rled_control.controllers.parts.parameters import jsonable, vector
from rled_control.controllers.parts.saturation import SaturationFunction, Tanh
from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

__all__ = ["CascadeController", "CascadeControllerState", "Gains", "LawOutput"]


class LawOutput(NamedTuple):
    """What :meth:`CascadeController.law` returns (a plain 2-tuple does as well).

    Attributes:
        desired_current: I_d (n,). [A]
        law_rate: the time derivative of the law's state (law_state_size,).
    """

    desired_current: np.ndarray
    law_rate: np.ndarray


class CascadeControllerState(NamedTuple):
    """A :class:`CascadeController`'s state split into its blocks.

    Attributes:
        law: the law's own state (law_state_size,).
        current_integral: ξ = ∫(I_d − I) dt of the PI loop (n,). [A·s]
    """

    law: np.ndarray
    current_integral: np.ndarray


class Gains(Mapping[str, Any]):
    """A law's gains by name, read-only: ``gains.K_p`` or ``gains["K_p"]``.

    Arrays are stored read-only; numbers as floats.
    """

    def __init__(self, values: Mapping[str, Any]) -> None:
        stored: dict[str, Any] = {}
        for key, value in values.items():
            if isinstance(value, np.ndarray | list | tuple):
                array = np.array(value, dtype=float)
                array.setflags(write=False)
                stored[key] = array
            else:
                stored[key] = value
        self._values = stored

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["_values"][name]
        except KeyError:
            raise AttributeError(
                f"no gain {name!r}; the gains are {sorted(self.__dict__['_values'])}"
            ) from None

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able gains."""
        return {key: jsonable(value) for key, value in self._values.items()}

    def __repr__(self) -> str:
        return f"Gains({self.to_dict()!r})"


class CascadeController(CurrentLoopCascade):
    """A desired-current law (the subclass's :meth:`law`) followed by the PI current loop.

    See the module docstring for the contract. The constructor is the one every subclass
    keeps (the registry's ``build`` calls it with the resolved settings).

    Args:
        regressor: the kinematic regressor (the chain's structure; never the true θ_J).
        target: X_d (m,). [m]
        gains: the law's gains by name (as :attr:`gains`).
        theta_J: the kinematic estimate θ̂_J (l,). [m]
        theta_K: the torque-constant estimate, diagonal of K̂_N, a scalar or (n,). [N·m/A]
        current_loop: the PI loop (:meth:`PICurrentLoop.tuned`).
        saturation: s(e) (default tanh).

    Raises:
        InvalidParameterError: a wrong size or a non-positive θ̂_K (named), a loop for another
            number of joints, or :meth:`initial_law_state` not 1-D.
    """

    def __init__(
        self,
        regressor: KinematicRegressorLike,
        target: ArrayLike,
        gains: Mapping[str, Any],
        theta_J: ArrayLike,
        theta_K: ArrayLike,
        current_loop: PICurrentLoop,
        saturation: SaturationFunction | None = None,
    ) -> None:
        n, m, l = int(regressor.n), int(regressor.m), int(regressor.l)  # noqa: E741
        self._regressor = regressor
        self._n, self._m = n, m
        target_array = vector("target", target)
        if target_array.shape != (m,):
            raise InvalidParameterError("target", target, f"must have shape ({m},)")
        theta_J_array = vector("theta_J", theta_J)
        if theta_J_array.shape != (l,):
            raise InvalidParameterError(
                "theta_J", theta_J, f"must have {l} entries, one per {list(regressor.names)}"
            )
        theta_K_array = np.array(np.broadcast_to(vector("theta_K", theta_K), (n,)), dtype=float)
        if not np.all(theta_K_array > 0.0):
            raise InvalidParameterError("theta_K", theta_K, "every entry must be > 0: I_d ∝ K̂_N⁻¹")
        theta_K_array.setflags(write=False)
        if isinstance(current_loop, PICurrentLoop) and current_loop.n != n:
            raise InvalidParameterError("current_loop", current_loop.n, f"must have n = {n}")
        if saturation is not None and not isinstance(saturation, SaturationFunction):
            raise InvalidParameterError("saturation", saturation, "must be a SaturationFunction")
        self._gains = gains if isinstance(gains, Gains) else Gains(gains)
        self._theta_J = theta_J_array
        self._theta_K = theta_K_array
        self._saturation = saturation if saturation is not None else Tanh()
        self._target_array = target_array
        law_state = np.asarray(self.initial_law_state(), dtype=float)
        if law_state.ndim != 1:
            raise InvalidParameterError(
                "initial_law_state()", law_state.shape, "must return a 1-D array"
            )
        super().__init__(current_loop, target_array, law_state)

    # ------------------------------------------------------------------ the subclass's law

    def law(self, measurement: Measurement, law_state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """I_d (n,) [A] and the law state's rate at a measurement (the subclass writes this).

        Args:
            measurement: X (m,) [m], q, q̇, I (n,).
            law_state: the law's own state (law_state_size,), read-only.

        Returns:
            ``(I_d, law_rate)``, e.g. a :class:`LawOutput`.
        """
        raise NotImplementedError(f"{type(self).__name__} must define law(measurement, law_state)")

    def initial_law_state(self) -> np.ndarray:
        """The law's own state at t = 0 (default: no state)."""
        return np.zeros(0)

    # ------------------------------------------------------------------ what the law reads

    @property
    def gains(self) -> Gains:
        """The law's gains by name."""
        return self._gains

    @property
    def theta_J(self) -> np.ndarray:
        """θ̂_J (l,), read-only [m]."""
        return self._theta_J

    @property
    def theta_K(self) -> np.ndarray:
        """Diagonal of K̂_N (n,), read-only [N·m/A]."""
        return self._theta_K

    @property
    def saturation(self) -> SaturationFunction:
        """s(e)."""
        return self._saturation

    @property
    def regressor(self) -> KinematicRegressorLike:
        """The kinematic regressor (structure only)."""
        return self._regressor

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return self._m

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The estimated Jacobian Ĵ(q, θ̂_J) (m, n) [m/rad]."""
        return self._regressor.jacobian(q, self._theta_J)

    def believed_position(self, q: np.ndarray) -> np.ndarray:
        """The tip the controller believes, h(q, θ̂_J) (m,) [m]."""
        return self._regressor.position(q, self._theta_J)

    def error(self, measurement: Measurement) -> np.ndarray:
        """The error e = X − X_d (m,) [m]."""
        return measurement.X - self._target_array

    # ------------------------------------------------------------------ the cascade's side

    def desired_current(
        self, measurement: Measurement, state: np.ndarray, derivative: np.ndarray
    ) -> np.ndarray:
        """I_d from :meth:`law`, its state's rate written into ``derivative``."""
        size = self.law_state_size
        law_state = state[:size].view()
        law_state.setflags(write=False)
        I_d, rate = self.law(measurement, law_state)
        derivative[:size] = rate
        return np.asarray(I_d, dtype=float)

    def desired_current_many(
        self,
        X: np.ndarray,  # noqa: N803
        q: np.ndarray,
        qd: np.ndarray,
        states: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`law` on each sample of a batch (the PI loop's current is not needed)."""
        size = self.law_state_size
        desired = np.empty((len(states), self._n))
        rates = np.empty((len(states), size))
        for i in range(len(states)):
            measurement = Measurement(X[i], q[i], qd[i], np.zeros(self._n))
            I_d, rate = self.law(measurement, states[i, :size])
            desired[i] = I_d
            rates[i] = rate
        return desired, rates

    # ------------------------------------------------------------------ describing

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The kinematic parameters θ̂_J has one entry per."""
        return tuple(self._regressor.names)

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """θ̂_J and θ̂_K, held at their initial values (the record shows what the law used)."""
        return (
            EstimateInfo(
                "theta_J",
                r"\hat\theta_J",
                "kinematic parameters (fixed)",
                "m",
                "kinematic_parameter",
                int(self._theta_J.size),
                truth="kinematic_parameters",
            ),
            EstimateInfo(
                "theta_K",
                r"\hat\theta_K",
                "diagonal of K̂_N in I_d (fixed)",
                "N·m/A",
                "joint",
                self._n,
                positive=True,
                truth="torque_constant",
            ),
        )

    def estimates_many(self, states: np.ndarray) -> Any:
        """θ̂_J and θ̂_K for each state of a batch (constant: nothing adapts them)."""
        count = len(states)
        return _Estimates(
            np.broadcast_to(self._theta_J, (count, self._theta_J.size)).copy(),
            np.broadcast_to(self._theta_K, (count, self._n)).copy(),
        )

    def frozen(self) -> CascadeController:
        """Itself: its estimates never move (a law that adapts overrides this)."""
        return self

    def unpack_state(self, state: np.ndarray) -> CascadeControllerState:
        """The law's state and ξ (views)."""
        size = self.law_state_size
        return CascadeControllerState(state[:size], state[size:])

    def settings(self) -> dict[str, Any]:
        """Gains, θ̂_J, θ̂_K, saturation and the current loop, JSON-able."""
        return {
            "gains": self._gains.to_dict(),
            "initial_estimates": {
                "theta_J": self._theta_J.tolist(),
                "theta_K": self._theta_K.tolist(),
            },
            "saturation": self._saturation.to_dict(),
            "current_loop": self.current_loop.to_dict(),
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self._n}, target={self._target_array.tolist()})"


class _Estimates(NamedTuple):
    theta_J: np.ndarray
    theta_K: np.ndarray
