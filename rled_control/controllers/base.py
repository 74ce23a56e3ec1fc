r"""The controller protocol every closed-loop controller of rled-control follows.

A controller is an immutable description (gains, target, estimates' bounds) plus a state
vector that the simulation owns and integrates. At each evaluation the controller sees only a
:class:`~rled_control.plant.rled_plant.Measurement` and its own state, and returns the armature
voltage
together with the time derivative of its state:

.. math::

    u = \kappa(y_{\text{meas}}, \xi), \qquad \dot\xi = f(y_{\text{meas}}, \xi).

In continuous-time simulation ξ is integrated with the plant in one ODE; a sampled-data
(digital) controller advances it once per sample with :meth:`Controller.advance`.

A controller describes itself: its :attr:`Controller.name` (the registry's name for its law),
its :meth:`Controller.settings` (JSON-able), its law with the estimates frozen
(:meth:`Controller.frozen`, for the local stability test), and its adaptive estimates
(:attr:`Controller.estimate_info`, one :class:`EstimateInfo` each: name, symbol, unit, size,
bounds, positivity, the true quantity it estimates). The simulation records exactly those
estimates, and the result's summary and figures show whatever a controller describes.

Optional capabilities are declared, not guessed from attribute names:

* on the base class, with a default every controller has: :attr:`Controller.parameter_names`
  (``()`` without kinematic estimates) and :attr:`Controller.desired_current_law` (``None``
  without the paper's step 1);
* as runtime-checkable protocols, for what only some laws can do:
  :class:`Retargetable` (``retargeted(target)``, for set-point sequences) and
  :class:`BelievesVelocity` (``believed_velocity(q, q̇, state)``, for a predicting camera).
  ``isinstance(controller, Retargetable)`` is the test.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from rled_control.measurement import Measurement

if TYPE_CHECKING:
    from rled_control.controllers.desired_current.law import DesiredCurrentLaw

#: What an estimate has one entry per: a joint, or a kinematic parameter of θ_J.
EstimateEntries = Literal["joint", "kinematic_parameter"]
#: The true plant quantities an estimate may estimate: the θ_J of the arm's URDF, or a field
#: of :class:`rled_control.plant.actuators.Actuators`.
TrueQuantity = Literal[
    "kinematic_parameters", "inductance", "resistance", "back_emf", "torque_constant"
]


@dataclass(frozen=True)
class EstimateInfo:
    r"""One adaptive estimate of a controller, as the record, the summary and the figures show it.

    Attributes:
        name: the estimate's one spelling in the code, the state, the result and the
            summary, e.g. ``"theta_K"`` (``result.estimates["theta_K"]``).
        symbol: its LaTeX symbol for figures, e.g. ``r"\hat\theta_K"``.
        meaning: what it is, e.g. ``"diagonal of K̂_N in I_d"``.
        unit: its unit, e.g. ``"N·m/A"``.
        entries: one entry per ``"joint"`` or per ``"kinematic_parameter"``.
        size: the number of entries.
        lower: the bound the law keeps it above (projection), one per entry (``-inf``: none),
            or ``None`` when the law does not bound it.
        upper: the bound the law keeps it below, as ``lower``.
        positive: the law needs every entry > 0 (it divides by it).
        truth: the true plant quantity it estimates, or ``None``.
        equation: the number of the equation that adapts it, e.g. ``"13"`` (or ``""``).
    """

    name: str
    symbol: str
    meaning: str
    unit: str
    entries: EstimateEntries
    size: int
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    positive: bool = False
    truth: TrueQuantity | None = None
    equation: str = ""

    @property
    def bounded(self) -> bool:
        """Whether the law keeps the estimate within bounds (:attr:`lower` or :attr:`upper`)."""
        return self.lower is not None or self.upper is not None

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary (``±inf`` bounds become JSON's ``±Infinity``)."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> EstimateInfo:
        """The description written by :meth:`to_json`."""
        values = dict(data)
        for key in ("lower", "upper"):
            if values.get(key) is not None:
                values[key] = tuple(float(v) for v in values[key])
        return cls(**values)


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
    """Base class: a controller with an explicit state vector.

    Attributes:
        name: the law's name in :mod:`rled_control.config.registry` (``"spid"``); the
            record names the controller by it (the class name when empty).
    """

    name: ClassVar[str] = ""

    @property
    @abstractmethod
    def target(self) -> np.ndarray:
        """The task-space set point X_d (m,) [m]."""

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """The adaptive estimates the controller keeps (default: none).

        :meth:`estimates_many` returns an object with one (N, size) attribute per name.
        """
        return ()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The kinematic parameters of θ_J its θ̂_J-like estimates have one entry per.

        ``()`` (the default) for a controller without kinematic estimates.
        """
        return ()

    @property
    def desired_current_law(self) -> DesiredCurrentLaw | None:
        """The paper's step 1, (9)-(15), when the controller is built on it (default: ``None``).

        ``rled-control check`` evaluates the sufficient conditions on this law's gains; a
        controller without it gets the local test only.
        """
        return None

    def settings(self) -> dict[str, Any]:
        """The controller's settings (gains, initial estimates, ...), JSON-able (default: {})."""
        return {}

    def frozen(self) -> Controller:
        """The same law with every adaptive estimate held at its initial value.

        The local stability test (:mod:`rled_control.analysis.linearization`) linearises this law. A
        controller without estimates is its own frozen law (the default); one with estimates
        must say how to freeze them.

        Raises:
            NotImplementedError: the controller has estimates and does not override this.
        """
        if self.estimate_info:
            raise NotImplementedError(
                f"{type(self).__name__} has adaptive estimates but no frozen() law"
            )
        return self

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
        """The estimates the controller uses for a batch of states (default: the raw blocks).

        The returned object has one (N, size) attribute per :attr:`estimate_info` name.
        """
        return self.unpack_state_many(states)

    def project_state(
        self,
        state: np.ndarray,
        rate: np.ndarray | None = None,
        rtol: float = 0.0,
        atol: float = 0.0,
    ) -> np.ndarray:
        """The state with every bounded estimate moved onto its bounds (default: as it is).

        An ODE solver steps the state of a projected adaptation law (14)-(15) past a bound by
        up to its tolerance; the continuous-time loop calls this after a short solver step and
        restarts the solver from the projected state when it differs (see
        :func:`rled_control.simulation.run.run_closed_loop`). Controllers without bounds keep
        this default.

        Round-off can also leave an estimate that rests on a bound a few ulp *inside* it while
        its raw rate pushes outward: the projected rate is then the raw rate just inside and
        zero on the bound, a jump no implicit step can satisfy (every step lands on one side
        with the other side's rate), and the solver's steps collapse. Given ``rate`` (the
        state's derivative), an estimate inside a bound by at most ``atol + rtol·|bound|`` (the
        solver's own error scale) whose rate points out through the bound is moved onto it
        too; one that moves inward is left where it is.

        Args:
            state: the controller's state (state_size,).
            rate: the controller state's derivative at ``state`` (state_size,), or ``None``
                (then only estimates outside their bounds move).
            rtol: the relative part of the band inside a bound [-].
            atol: the absolute part of the band inside a bound [the estimate's unit].

        Returns:
            The projected state: a new array, or ``state`` itself when every estimate is
            inside its bounds (or nothing is bounded).
        """
        return state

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


@runtime_checkable
class Retargetable(Protocol):
    """A controller that can be rebuilt for another target (set-point sequences).

    :func:`rled_control.simulation.setpoints.run_setpoints` needs it; SP-ID has it.
    """

    def retargeted(self, target: ArrayLike) -> Controller:
        """The same controller (gains, initial estimates) for the set point ``target``."""
        ...


@runtime_checkable
class BelievesVelocity(Protocol):
    """A controller that can say the tip velocity it believes, Ĵ(q, θ̂_J) q̇.

    A predicting camera (:class:`rled_control.plant.camera.Camera`, ``predict: true``)
    extrapolates the late frame with it; SP-ID has it.
    """

    def believed_velocity(self, q: ArrayLike, qd: ArrayLike, state: np.ndarray) -> np.ndarray:
        """Ĵ(q, θ̂_J) q̇ (m,) [m/s] at the joint state and the controller state ``state``."""
        ...
