r"""The task-space SP-ID controller of Liu & Poignet for RLED arms (eqs. 9-15 and 36-40).

Desired current (backstepping step 1), with :math:`e = X - X_d`:

.. math::

    I_d &= -\hat K_N^{-1}\left(\hat J^T(q) K_p s(e) + K_v v + K_I z\right), \quad
        \dot z = y \qquad (9) \\
    \dot v &= -\Lambda v + \dot q + \alpha \hat J^T(q) s(e) \qquad (10) \\
    y &= \dot q + \alpha \hat J^T(q) s(e) \qquad (11) \\
    \dot{\hat\theta}_J &= \Phi_1 L_1 \left[Y_J^T(q, \dot q) s(e)
        - Y_h^T(q)\,\Gamma\,\varepsilon\right], \quad
        \varepsilon = h(q, \hat\theta_J) - X \qquad (12 + \text{composite}) \\
    \dot{\hat\theta}_K &= -\Phi_2 L_2 \operatorname{diag}(\dot q) \hat J^T(q) s(e) \qquad (13)

Voltage (step 2), with :math:`\tilde I = I - I_d`:

.. math::

    u &= \hat L \dot I_d + \hat R I_d + \hat K_E \dot q - K_D \tilde I
        - \operatorname{diag}(y)\hat\theta_{K'_N} \qquad (36) \\
    \dot{\hat\theta}_L &= -L_L \operatorname{diag}(\dot I_d)\tilde I, \quad
    \dot{\hat\theta}_R = -L_R \operatorname{diag}(I_d)\tilde I, \quad
    \dot{\hat\theta}_{K_E} = -L_E \operatorname{diag}(\dot q)\tilde I, \quad
    \dot{\hat\theta}_{K'_N} = L_N \operatorname{diag}(y)\tilde I \qquad (37-40)

:math:`\dot I_d` is computed analytically from what the controller has, without
:math:`\ddot q` and without the true Jacobian. Writing :math:`w = \hat J^T k_p s(e) + K_v v +
K_I z` so that :math:`I_d = -w / \hat\theta_K` (elementwise; :math:`\hat K_N` is diagonal),

.. math::

    \dot I_d &= -\dot w / \hat\theta_K + w\, \dot{\hat\theta}_K / \hat\theta_K^2 \\
    \dot w &= \dot{\hat J}^T k_p s(e) + \hat J^T k_p \left(s'(e) \odot \hat{\dot e}\right)
        + K_v \dot v + K_I y, \qquad \hat{\dot e} = \hat J(q)\dot q,

where :math:`\dot{\hat J}` is the total derivative of :math:`\hat J(q, \hat\theta_J)` along
:math:`(\dot q, \dot{\hat\theta}_J)` with the projected rate (``regressor.jacobian_dot``).
The only approximation is :math:`\hat{\dot e}`: the true :math:`\dot e = J(q)\dot q` needs the
unknown kinematics (DESIGN notes); it is exact when :math:`\hat\theta_J = \theta_J`.

Law (12) is the paper's when Γ = 0 (the default; the composite term is then skipped, so the
law is the paper's bit for bit). With Γ ⪰ 0 (diagonal, one entry per task axis) the
*composite* term adds the prediction error of the believed tip: for link-length parameters
:math:`h(q, \theta) = Y_h(q)\theta + h_0(q)`, so :math:`\varepsilon = Y_h(q)(\hat\theta_J -
\theta_J) = -Y_h \Delta\theta_J` is available from the measured X without knowing
:math:`\theta_J`, and the term adds :math:`-k_p \varepsilon^T \Gamma \varepsilon \le 0` to
:math:`\dot V_1` of (18) (DESIGN.md section 5, with the projection and the one new cross term
it brings). Φ₁ (14) acts on the composite rate.

Step 1, (9)-(15) with İ_d, is
:class:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw`, which the baselines
that track I_d with a PI current loop share; this module adds step 2, (36)-(40).

The controller is built from a kinematic regressor, a target and its own gains and estimates:
it has no access to the plant or the true arm model (it cannot read M, C, g, B, L, R, K_E,
K_N or θ_J), and :meth:`SPIDController.step` sees only a
:class:`~rled_control.plant.rled_plant.Measurement` and the controller state.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import Controller, EstimateInfo
from rled_control.controllers.desired_current.law import DesiredCurrentLaw
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.parameters import sized as _sized
from rled_control.controllers.parts.reference_path import ReferencePath
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.controllers.spid.batch import evaluate_many, prediction_error_many
from rled_control.controllers.spid.state import (
    SPIDOutput,
    SPIDState,
    spid_estimate_info,
    spid_slices,
    unpack_state,
    unpack_state_many,
)
from rled_control.controllers.spid.step import step
from rled_control.controllers.spid.values import SPIDBounds, SPIDEstimates, SPIDGains
from rled_control.controllers.spid.variants import frozen, retargeted, with_gains
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

__all__ = [
    "KinematicRegressorLike",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
    "spid_estimate_info",
]


class SPIDController(Controller):
    """Task-space SP-ID regulation of an RLED arm with uncertain kinematics and actuators.

    State layout (length 7n + l): ``[v, z, theta_J, theta_K, theta_L, theta_R, theta_KE,
    theta_KN_prime]`` (see :class:`SPIDState`); with a reference path the clock τ follows
    θ̂_K (length 7n + l + 1, :func:`~rled_control.controllers.spid.state.spid_slices`).

    Args:
        regressor: the kinematic regressor of the arm (Ĵ, Y_J, dĴ/dt); it carries the chain
            structure only, never the true parameters or dynamics.
        target: the desired task position X_d (m,). [m]
        gains: :class:`SPIDGains`; sizes must match n (joints) and l (parameters).
        initial_estimates: :class:`SPIDEstimates` at t = 0.
        bounds: :class:`SPIDBounds` of the projections (14)-(15).
        saturation: the saturated function s(e) (default tanh).
        adapt: when False every adaptation rate is zero (estimates frozen at their initial
            values): the non-adaptive law, e.g. for an exact-estimates sanity check.
        limit_avoidance: an **extension of the paper's law**: the joint-limit barrier of
            :mod:`rled_control.controllers.parts.limit_avoidance`, whose gradient joins Ĵᵀ s(e) in
            (9)-(11) and (13); ``None`` (default) is the paper's law exactly.
        torque_adaptation: ``"paper"`` (default), θ̂_K by (13); ``"complete"``, an
            **extension**: θ̂_K by (13c) of DESIGN.md section 11 (θ̂̇_K = Φ₂ L₂ᶜ diag(y) I_d,
            L₂ᶜ = L₂ θ̂_K(0)/k_p), whose Lyapunov argument has no missing term. The compiled
            kernel refuses it (Python path).
        reference_path: an **extension**: the moving set-point X_r(τ) on a path planned on
            the believed model, its feed-forward and null-space term (``parts.reference_path``);
            ``None`` (default) is the paper's law exactly.
        velocity_shaping: an **extension**, α p_S in y (``parts.velocity_shaping``); ``None``.

    Raises:
        InvalidParameterError: wrong target shape or non-finite target, wrong gain sizes
            (the message names the gain), initial θ̂_J outside its bounds, θ̂_K below
            theta_K_min, or sizes that do not match the regressor.
    """

    def __init__(
        self,
        regressor: KinematicRegressorLike,
        target: ArrayLike,
        gains: SPIDGains,
        initial_estimates: SPIDEstimates,
        bounds: SPIDBounds,
        saturation: SaturationFunction | None = None,
        adapt: bool = True,
        limit_avoidance: LimitAvoidance | None = None,
        torque_adaptation: str = "paper",
        reference_path: ReferencePath | None = None,
        velocity_shaping: VelocityShaping | None = None,
    ) -> None:
        n, m, l = int(regressor.n), int(regressor.m), int(regressor.l)  # noqa: E741
        if not isinstance(gains, SPIDGains):
            raise InvalidParameterError("gains", gains, "must be an SPIDGains")
        if not isinstance(initial_estimates, SPIDEstimates):
            raise InvalidParameterError(
                "initial_estimates", initial_estimates, "must be an SPIDEstimates"
            )
        if not isinstance(bounds, SPIDBounds):
            raise InvalidParameterError("bounds", bounds, "must be an SPIDBounds")
        est = initial_estimates
        # step 1, (9)-(15): target, saturation, barrier, its gains and θ̂_J(0), θ̂_K(0) checked
        self._desired = DesiredCurrentLaw.from_gains(
            regressor,
            target,
            gains,
            theta_J=est.theta_J,
            theta_K=est.theta_K,
            bounds=bounds,
            saturation=saturation,
            adapt=adapt,
            limit_avoidance=limit_avoidance,
            torque_adaptation=torque_adaptation,
            reference_path=reference_path,
            velocity_shaping=velocity_shaping,
        )
        self._torque_adaptation = torque_adaptation
        self._barrier = limit_avoidance
        self._regressor = regressor
        self._target = self._desired.target
        self._saturation = self._desired.saturation
        self._adapt = bool(adapt)
        self._n, self._m, self._l = n, m, l
        self._parameter_names = tuple(regressor.names)

        joints = f"n = {n} joints"
        self._K_D = _sized("K_D", gains.K_D, n, joints)
        self._L_L = _sized("L_L", gains.L_L, n, joints)
        self._L_R = _sized("L_R", gains.L_R, n, joints)
        self._L_E = _sized("L_E", gains.L_E, n, joints)
        self._L_N = _sized("L_N", gains.L_N, n, joints)
        self._gains = gains
        self._bounds = bounds
        self._theta_J_min = bounds.theta_J_min
        self._theta_J_max = bounds.theta_J_max
        self._theta_K_min = bounds.theta_K_min
        self._initial_estimates = est
        blocks = (
            self._desired.initial_head,  # v = 0, z = 0, θ̂_J(0), θ̂_K(0) (, τ = 0)
            _sized("theta_L", est.theta_L, n, joints),
            _sized("theta_R", est.theta_R, n, joints),
            _sized("theta_KE", est.theta_KE, n, joints),
            _sized("theta_KN_prime", est.theta_KN_prime, n, joints),
        )
        self._initial_state = np.concatenate(blocks)
        self._initial_state.setflags(write=False)
        self._slices = spid_slices(self._desired.slices, n)
        self._jacobian = regressor.jacobian
        self._state_shape = (self._slices.size,)
        self._signs_4 = np.array([1.0, 1.0, 1.0, -1.0])  # u = L̂İ_d + R̂I_d + K̂_E q̇ − K̂'_N y
        self._actuator_start = self._slices.theta_L.start
        self._actuator_gains = np.vstack((-self._L_L, -self._L_R, -self._L_E, self._L_N))

    # ---------------------------------------------------------------------------------- API

    name = "spid"

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """θ̂_J, θ̂_K, K̂'_N, L̂, R̂, K̂_E (see :func:`spid_estimate_info`)."""
        return spid_estimate_info(self._n, self._l, self._bounds)

    def settings(self) -> dict[str, Any]:
        """Gains, initial estimates, bounds, saturation, ``adapt`` and the barrier, JSON-able.

        ``torque_adaptation`` is listed only when it is not the paper's (13), and
        ``reference_path`` and ``velocity_shaping`` (the extensions) only when given.
        """
        extra: dict[str, Any] = {}
        if self._torque_adaptation != "paper":
            extra["torque_adaptation"] = self._torque_adaptation
        for name in ("reference_path", "velocity_shaping"):  # the extensions, when given
            if (value := getattr(self._desired, name)) is not None:
                extra[name] = value.to_dict()
        return {
            "gains": self._gains.to_dict(),
            "initial_estimates": self._initial_estimates.to_dict(),
            "bounds": self._bounds.to_dict(),
            "saturation": self._saturation.to_dict(),
            "adapt": self._adapt,
            "limit_avoidance": None if self._barrier is None else self._barrier.to_dict(),
            **extra,
        }

    def frozen(self) -> SPIDController:
        """The same law with every adaptation rate zero (``adapt=False``), without a path.

        A reference path is dropped (:mod:`~rled_control.controllers.spid.variants` says why).
        """
        return frozen(self)

    @property
    def desired_current_law(self) -> DesiredCurrentLaw:
        """Step 1, (9)-(15) (its gains, initial θ̂_J, θ̂_K, bounds, saturation)."""
        return self._desired

    @property
    def regressor(self) -> KinematicRegressorLike:
        """The kinematic regressor (structure only; no true parameters)."""
        return self._regressor

    @property
    def target(self) -> np.ndarray:
        """The desired task position X_d (m,), read-only [m]."""
        return self._target

    @property
    def gains(self) -> SPIDGains:
        """The gains as given."""
        return self._gains

    @property
    def bounds(self) -> SPIDBounds:
        """The projection bounds."""
        return self._bounds

    @property
    def initial_estimates(self) -> SPIDEstimates:
        """The estimates at t = 0 as given."""
        return self._initial_estimates

    @property
    def saturation(self) -> SaturationFunction:
        """The saturated function s(e)."""
        return self._saturation

    @property
    def limit_avoidance(self) -> LimitAvoidance | None:
        """The joint-limit barrier (an extension of the paper's law), or ``None``."""
        return self._barrier

    @property
    def reference_path(self) -> ReferencePath | None:
        """The moving set-point on a believed path (an extension), or ``None``."""
        return self._desired.reference_path

    @property
    def torque_adaptation(self) -> str:
        """The law of θ̂_K: ``"paper"`` (13) or ``"complete"`` (13c, an extension)."""
        return self._torque_adaptation

    @property
    def adapt(self) -> bool:
        """Whether the estimates adapt (False: all adaptation rates are zero)."""
        return self._adapt

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return self._m

    @property
    def l(self) -> int:  # noqa: E743
        """Number of kinematic parameters."""
        return self._l

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the kinematic parameters θ_J (the regressor's)."""
        return self._parameter_names

    @property
    def state_size(self) -> int:
        """7n + l (7n + l + 1 with a reference path: the clock τ)."""
        return self._slices.size

    def retargeted(self, target: ArrayLike) -> SPIDController:
        """This controller for another target X_d (same regressor, gains, estimates, bounds).

        The saturation, ``adapt`` and the joint-limit barrier are kept too; a reference
        path is dropped (it leads to the old target; the result's state has no clock τ). With
        ``run_closed_loop(..., controller_state0=...)`` a run continues from where the last
        ended towards a new set-point (:func:`rled_control.simulation.setpoints.run_setpoints`).

        Raises:
            InvalidParameterError: a target of the wrong shape or not finite.
        """
        return retargeted(self, target)

    def with_gains(self, gains: SPIDGains) -> SPIDController:
        """This controller (its reference path too) with other gains, e.g. another Γ.

        Raises:
            InvalidParameterError: gains of the wrong sizes (see the constructor).
        """
        return with_gains(self, gains)

    def initial_state(self) -> np.ndarray:
        """``[v = 0, z = 0, θ̂_J(0), θ̂_K(0), (τ = 0,) L̂(0), R̂(0), K̂_E(0), K̂'_N(0)]`` (A9)."""
        return self._initial_state.copy()

    def unpack_state(self, state: np.ndarray) -> SPIDState:
        """Split a controller state (state_size,) into views of its blocks.

        Raises:
            InvalidParameterError: wrong shape.
        """
        return unpack_state(self._slices, state)

    def step(self, measurement: Measurement, state: np.ndarray) -> SPIDOutput:
        """Evaluate eqs. (9)-(15) and (36)-(40) on a measurement and the controller state.

        This is the hot path of every simulation (optimised: few NumPy calls, no per-call
        validation beyond the state shape). :meth:`evaluate_many` is the same law written
        plainly over a batch; the tests check that the two agree.

        Args:
            measurement: X (m,), q, q̇, I (n,): everything the controller may see.
            state: the controller state (state_size,).

        Returns:
            :class:`SPIDOutput` of arrays allocated by this call (``y`` is a view of
            ``state_derivative``; ``desired_current`` and ``desired_current_rate`` share one
            buffer); the inputs are not modified.

        Raises:
            InvalidParameterError: ``state`` has the wrong shape.
        """
        return step(self, measurement, state)

    def evaluate_many(
        self,
        X: ArrayLike,  # noqa: N803 (paper symbol)
        q: ArrayLike,
        qd: ArrayLike,
        I: ArrayLike,  # noqa: E741, N803
        states: ArrayLike,
    ) -> SPIDOutput:
        """The law of :meth:`step` on a batch of N samples, written plainly (reference form).

        Used to record outputs after a continuous-time run (one pass instead of one
        :meth:`step` per output sample) and as an independent check of :meth:`step`.

        Args:
            X: task positions (N, m). [m]
            q: joint positions (N, n).
            qd: joint velocities (N, n).
            I: currents (N, n). [A]
            states: controller states (N, state_size).

        Returns:
            :class:`SPIDOutput` with a leading batch axis on every field.
        """
        return evaluate_many(self, X, q, qd, I, states)

    def unpack_state_many(self, states: np.ndarray) -> SPIDState:
        """Split a batch of states (N, state_size) into (N, ·) views of the blocks."""
        return unpack_state_many(self._slices, states)

    def estimates_many(self, states: np.ndarray) -> SPIDState:
        """The estimates the controller uses, for a batch of states (N, state_size).

        Like :meth:`unpack_state_many`, with θ̂_J and θ̂_K projected onto their bounds: an ODE
        solver may step the integrator's state past a bound by its tolerance, and the
        controller (:meth:`step`) then uses the projection.
        """
        blocks = self.unpack_state_many(states)
        theta_J, theta_K = self._desired.projected(blocks.theta_J, blocks.theta_K)
        return blocks._replace(theta_J=theta_J, theta_K=theta_K)

    def believed_velocity(self, q: ArrayLike, qd: ArrayLike, state: np.ndarray) -> np.ndarray:
        r"""The task velocity the controller believes, :math:`\hat J(q, \hat\theta_J)\dot q` [m/s].

        θ̂_J is the state's, projected onto its bounds. A camera that predicts its frames
        forward (:class:`~rled_control.plant.camera.Camera` with ``predict=True``) uses it.

        Args:
            q: joint positions (n,).
            qd: joint velocities (n,).
            state: the controller state (state_size,).
        """
        theta_J = np.clip(state[self._slices.theta_J], self._theta_J_min, self._theta_J_max)
        velocity: np.ndarray = self._jacobian(np.asarray(q, dtype=float), theta_J).dot(qd)
        return velocity

    def prediction_error_many(
        self,
        X: ArrayLike,  # noqa: N803 (paper symbol)
        q: ArrayLike,
        theta_J: ArrayLike,
    ) -> np.ndarray:
        r"""The believed tip's error :math:`\varepsilon = h(q, \hat\theta_J) - X`, for a batch.

        The composite term's signal and, against the true X, how far the believed tip (the
        playback's magenta marker) is from the true one. θ̂_J is projected onto its bounds
        first, as the controller does (:meth:`estimates_many`), so the estimates of a state
        vector or of a :class:`~rled_control.results.result.SimulationResult` can be passed as they
        are.

        Args:
            X: task positions (N, m). [m]
            q: joint positions (N, n).
            theta_J: kinematic estimates θ̂_J (N, l). [m]

        Returns:
            ε (N, m). [m]
        """
        return prediction_error_many(self._regressor, self._bounds, X, q, theta_J)

    def project_state(
        self,
        state: np.ndarray,
        rate: np.ndarray | None = None,
        rtol: float = 0.0,
        atol: float = 0.0,
    ) -> np.ndarray:
        """θ̂_J clipped into [θ_min, θ_max] and θ̂_K to ≥ theta_K_min (14)-(15), if outside.

        With ``rate``, also onto a bound an estimate a band ``atol + rtol·|bound|`` inside it
        whose rate pushes it out (:meth:`Controller.project_state`).
        """
        return self._desired.project_state(state, rate, rtol, atol)

    def advance(self, state: np.ndarray, state_derivative: np.ndarray, dt: float) -> np.ndarray:
        r"""One forward-Euler step of the digital controller, with discrete projection.

        Forward Euler can step an estimate past a projection bound within one period
        (Φ₁, Φ₂ act on the rate, which is only sampled); the discrete counterpart of (14)-(15)
        clips θ̂_J back into [θ_min, θ_max] and θ̂_K to ≥ theta_K_min.

        .. math::

            \xi_{k+1} = \Pi\left(\xi_k + \Delta t\, \dot\xi_k\right)
        """
        new = state + dt * state_derivative
        self._desired.project_in_place(new)
        return new

    def __repr__(self) -> str:
        return (
            f"SPIDController(n={self._n}, m={self._m}, l={self._l}, "
            f"target={self._target.tolist()}, saturation={self._saturation!r}, "
            f"adapt={self._adapt}, limit_avoidance={self._barrier!r}"
            f"{'' if self.reference_path is None else ', reference_path=...'})"
        )
