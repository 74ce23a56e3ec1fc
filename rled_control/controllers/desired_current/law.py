r"""The paper's step 1: the desired armature current of Liu & Poignet (eqs. 9-15).

Backstepping step 1 designs the current :math:`I_d` the motors should carry, with
:math:`e = X - X_d`:

.. math::

    I_d &= -\hat K_N^{-1}\left(\hat J^T(q) K_p s(e) + K_v v + K_I z\right), \quad
        \dot z = y \qquad (9) \\
    \dot v &= -\Lambda v + \dot q + \alpha \hat J^T(q) s(e) \qquad (10) \\
    y &= \dot q + \alpha \hat J^T(q) s(e) \qquad (11) \\
    \dot{\hat\theta}_J &= \Phi_1 L_1 \left[Y_J^T(q, \dot q) s(e)
        - Y_h^T(q)\,\Gamma\,\varepsilon\right], \quad
        \varepsilon = h(q, \hat\theta_J) - X \qquad (12 + \text{composite}) \\
    \dot{\hat\theta}_K &= -\Phi_2 L_2 \operatorname{diag}(\dot q) \hat J^T(q) s(e) \qquad (13)

with the projections Φ₁ (14) and Φ₂ (15) of :mod:`rled_control.controllers.parts.projection`. Its
rate
:math:`\dot I_d`, which the SP-ID voltage (36) feeds forward, is computed analytically from
what the controller has (no :math:`\ddot q`, no true Jacobian): with
:math:`w = \hat J^T k_p s(e) + K_v v + K_I z`, so that :math:`I_d = -w / \hat\theta_K`
elementwise,

.. math::

    \dot I_d &= -\dot w / \hat\theta_K + w\, \dot{\hat\theta}_K / \hat\theta_K^2 \\
    \dot w &= \dot{\hat J}^T k_p s(e) + \hat J^T k_p \left(s'(e) \odot \hat J(q)\dot q\right)
        + K_v \dot v + K_I y,

:math:`\dot{\hat J}` the total derivative of :math:`\hat J(q, \hat\theta_J)` along
:math:`(\dot q, \dot{\hat\theta}_J)` (``regressor.jacobian_dot``).

Γ = 0 (the default) is the paper's law (12) bit for bit (the composite term is skipped); Γ ⪰ 0,
one entry per task axis, adds the composite kinematic term, an extension
(:mod:`rled_control.controllers.spid.law` and DESIGN.md section 5).

The optional joint-limit barrier (:mod:`rled_control.controllers.parts.limit_avoidance`, an
extension) replaces
:math:`\hat J^T s(e)` by :math:`\hat J^T s(e) + \nabla\mathcal B(q)` in (9)-(11) and (13).

The optional reference path (:mod:`rled_control.controllers.parts.reference_path`, an
extension) replaces X_d by the moving set-point X_r(τ) in e, adds its feed-forward and a
null-space term to y and −Ẋ_r to ê̇; its clock τ ends the head; X_r = X_d exactly from T* on.
The optional velocity shaping (:mod:`rled_control.controllers.parts.velocity_shaping`, an
extension) adds α p_S to y only.

:class:`DesiredCurrentLaw` is this step alone, shared by the controllers that use it: the
SP-ID law (:mod:`rled_control.controllers.spid.law`, which adds the voltage (36)-(40)) and the
cascades that track :math:`I_d` with a PI current loop instead
(:mod:`rled_control.controllers.adaptive_jacobian_cascade.law`,
:mod:`rled_control.controllers.approximate_jacobian.law`). It works on the head of its
controller's state vector, ``[v, z, θ̂_J, θ̂_K, ...]`` (:class:`StepOneSlices`), and writes the
rates of those blocks into the controller's derivative buffer. It is built from the kinematic
regressor's structure, the target and its own gains and estimates; it has no access to the
plant or the true arm.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rled_control.controllers.base import EstimateInfo
from rled_control.controllers.desired_current.batch import evaluate_many
from rled_control.controllers.desired_current.bounds import (
    check_theta_J,
    check_theta_K,
    interior_box,
    project_in_place,
    project_state,
    projected,
)
from rled_control.controllers.desired_current.moving_setpoint import (
    MovingSetpoint,
    check_reference_path,
)
from rled_control.controllers.desired_current.shaping import bind_shaping, check_limit_avoidance
from rled_control.controllers.desired_current.step import evaluate
from rled_control.controllers.desired_current.values import (
    TORQUE_ADAPTATIONS,
    DesiredCurrent,
    DesiredCurrentBatch,
    DesiredCurrentGains,
    StepOneSlices,
    step_one_estimate_info,
)
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.parameters import diagonal_gain, sized, vector
from rled_control.controllers.parts.reference_path import ReferencePath
from rled_control.controllers.parts.saturation import SaturationFunction, Tanh
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
from rled_control.controllers.protocols import (
    KinematicRegressorLike,
    ProjectionBounds,
    StepOneGainsLike,
)
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

__all__ = [
    "TORQUE_ADAPTATIONS",
    "DesiredCurrent",
    "DesiredCurrentBatch",
    "DesiredCurrentGains",
    "DesiredCurrentLaw",
    "StepOneSlices",
    "step_one_estimate_info",
]


class DesiredCurrentLaw:
    """Step 1 of the paper, eqs. (9)-(15): I_d, its rate, and the rates of v, z, θ̂_J, θ̂_K.

    Args:
        regressor: the kinematic regressor (Ĵ, Y_J, dĴ/dt); the chain's structure only.
        target: the desired task position X_d (m,). [m]
        k_p: K_p = k_p I (eq. 9).
        K_v: (eq. 9), a scalar or (n,).
        K_I: (eq. 9), a scalar or (n,).
        Lambda: Λ (eq. 10), a scalar or (n,). [1/s]
        alpha: α (eqs. 10-11).
        L_1: (eq. 12), a scalar or (l,); only read when ``adapt``.
        L_2: (eq. 13), a scalar or (n,); only read when ``adapt``.
        theta_J: θ̂_J(0) (l,), inside ``bounds``. [m]
        theta_K: θ̂_K(0), a scalar or (n,), ≥ ``bounds.theta_K_min``. [N·m/A]
        bounds: the projection bounds (14)-(15).
        saturation: s(e) (default tanh).
        adapt: whether (12)-(13) adapt θ̂_J, θ̂_K (False: their rates are zero).
        limit_avoidance: the joint-limit barrier (an extension), or ``None``.
        Gamma: Γ ⪰ 0 of the composite kinematic term (an extension), a scalar or (m,);
            ``None`` or 0: the paper's law (12), the term skipped.
        torque_adaptation: ``"paper"`` (default), θ̂_K by (13); ``"complete"``, by (13c),
            θ̂̇_K = Φ₂ L₂ᶜ diag(y) I_d, L₂ᶜ = L₂ θ̂_K(0)/k_p (DESIGN.md section 11: with it
            V̇₁ = −W₁ holds exactly, for constant weights).
        reference_path: the moving set-point X_r(τ) on a believed path, its feed-forward and
            null-space term (an extension,
            :mod:`rled_control.controllers.parts.reference_path`); the head then ends with the
            clock τ. ``None`` (default): X_d constant, the paper's law exactly.
        velocity_shaping: the metric-shaped velocity reference α p_S in y (an extension,
            :mod:`rled_control.controllers.parts.velocity_shaping`); ``None``: the paper's y.

    Raises:
        InvalidParameterError: wrong target shape, a gain of the wrong size or a negative Γ,
            an adaptation gain missing with ``adapt``, sizes that do not match the regressor,
            or a reference path for another number of joints or parameters.
        OutsideBoundsError: θ̂_J(0) outside its bounds, θ̂_K(0) below theta_K_min.
    """

    def __init__(
        self,
        regressor: KinematicRegressorLike,
        target: Any,
        *,
        k_p: float,
        K_v: np.ndarray,
        K_I: np.ndarray,
        Lambda: np.ndarray,
        alpha: float,
        L_1: np.ndarray | None,
        L_2: np.ndarray | None,
        theta_J: np.ndarray,
        theta_K: np.ndarray,
        bounds: ProjectionBounds,
        saturation: SaturationFunction | None = None,
        adapt: bool = True,
        limit_avoidance: LimitAvoidance | None = None,
        Gamma: Any = None,
        torque_adaptation: str = "paper",
        reference_path: ReferencePath | None = None,
        velocity_shaping: VelocityShaping | None = None,
    ) -> None:
        n, m, l = int(regressor.n), int(regressor.m), int(regressor.l)  # noqa: E741
        check_reference_path(reference_path, n, l)
        self._reference_path = reference_path
        check_limit_avoidance(limit_avoidance, n)
        self._barrier = limit_avoidance
        self._shaping = bind_shaping(velocity_shaping, limit_avoidance, float(alpha))
        saturation = Tanh() if saturation is None else saturation
        if not isinstance(saturation, SaturationFunction):
            raise InvalidParameterError(
                "saturation",
                saturation,
                "must be a rled_control.controllers.parts.saturation.SaturationFunction",
            )
        target_array = vector("target", target)
        if target_array.shape != (m,):
            raise InvalidParameterError(
                "target", target, f"must have shape ({m},) (task axes of the regressor)"
            )
        self._regressor = regressor
        self._target = target_array
        self._saturation = saturation
        self._adapt = bool(adapt)
        self._n, self._m, self._l = n, m, l
        self._parameter_names = tuple(regressor.names)

        joints = f"n = {n} joints"
        params = f"l = {l} kinematic parameters {self._parameter_names}"
        self._k_p = float(k_p)
        self._alpha = float(alpha)
        self._K_v = sized("K_v", np.asarray(K_v, dtype=float), n, joints)
        self._K_I = sized("K_I", np.asarray(K_I, dtype=float), n, joints)
        self._Lambda = sized("Lambda", np.asarray(Lambda, dtype=float), n, joints)
        if self._adapt and (L_1 is None or L_2 is None):
            raise InvalidParameterError(
                "L_1/L_2", (L_1, L_2), "the adaptation gains are needed when adapt is true"
            )
        self._L_1 = np.zeros(l) if L_1 is None else sized("L_1", np.asarray(L_1), l, params)
        self._L_2 = np.zeros(n) if L_2 is None else sized("L_2", np.asarray(L_2), n, joints)
        gamma = diagonal_gain("Gamma", 0.0 if Gamma is None else Gamma, allow_zero=True)
        self._Gamma = sized("Gamma", gamma, m, f"m = {m} task axes")
        self._composite = self._adapt and bool(np.any(self._Gamma > 0.0))
        if torque_adaptation not in TORQUE_ADAPTATIONS:
            raise InvalidParameterError(
                "torque_adaptation", torque_adaptation, f"must be one of {TORQUE_ADAPTATIONS}"
            )
        self._torque_adaptation = torque_adaptation
        self._complete = self._adapt and torque_adaptation == "complete"

        if bounds.theta_J_min.shape != (l,):
            raise InvalidParameterError(
                "theta_J_min/theta_J_max",
                bounds.theta_J_min.tolist(),
                f"must have {l} entries ({params})",
            )
        self._bounds = bounds
        self._theta_J_min = bounds.theta_J_min
        self._theta_J_max = bounds.theta_J_max
        self._theta_K_min = bounds.theta_K_min

        theta_J0 = vector("theta_J", theta_J)
        if theta_J0.shape != (l,):
            raise InvalidParameterError(
                "theta_J", theta_J0.tolist(), f"must have {l} entries ({params})"
            )
        check_theta_J(theta_J0, bounds, self._parameter_names)
        theta_K0 = sized("theta_K", np.asarray(theta_K, dtype=float), n, joints)
        check_theta_K(theta_K0, bounds)
        # (13c)'s gain: the paper's Lyapunov weight k_p/(θ̂_K L₂) of Δθ_K at θ̂_K(0)
        self._L_2_complete = self._L_2 * theta_K0 / self._k_p
        self._L_2_complete.setflags(write=False)
        clock = np.zeros(0 if reference_path is None else 1)  # τ(0) = 0, with a path only
        self._initial_head = np.concatenate((np.zeros(2 * n), theta_J0, theta_K0, clock))
        self._initial_head.setflags(write=False)
        self._slices = StepOneSlices(
            v=slice(0, n),
            z=slice(n, 2 * n),
            theta_J=slice(2 * n, 2 * n + l),
            theta_K=slice(2 * n + l, 3 * n + l),
            size=3 * n + l + clock.size,
            tau=None if reference_path is None else slice(3 * n + l, 3 * n + l + 1),
        )
        if reference_path is not None:  # the moving set-point's shortcuts (moving_setpoint.py)
            self._path = MovingSetpoint(reference_path, regressor, self._target)
            self._tau_index = 3 * n + l
        # Hot-path shortcuts (bound methods of the regressor and the saturation).
        self._jacobian = regressor.jacobian
        self._Y = regressor.Y
        self._jacobian_dot = regressor.jacobian_dot
        if self._composite:  # the composite term's h(q, θ̂_J) and Y_h(q)
            self._position = regressor.position
            self._Y_h = regressor.Y_h
        self._s_and_prime = saturation.s_and_prime
        self._KvKI = np.hstack((np.diag(self._K_v), np.diag(self._K_I)))  # (n, 2n)
        self._neg_L_2 = -self._L_2
        # Hot-path test "θ̂_J and θ̂_K strictly inside their bounds": |θ̂ − mid| < half on the
        # contiguous block [θ̂_J, θ̂_K] (conservative; see interior_box)
        self._JK = slice(self._slices.theta_J.start, self._slices.theta_K.stop)
        self._JK_mid, self._JK_half = interior_box(bounds, n)
        self._zero_l = np.zeros(l)
        self._zero_l.setflags(write=False)
        self._zero_n = np.zeros(n)
        self._zero_n.setflags(write=False)

    @classmethod
    def from_gains(
        cls,
        regressor: KinematicRegressorLike,
        target: Any,
        gains: StepOneGainsLike,
        *,
        theta_J: Any,
        theta_K: Any,
        bounds: ProjectionBounds,
        saturation: SaturationFunction | None = None,
        adapt: bool = True,
        limit_avoidance: LimitAvoidance | None = None,
        torque_adaptation: str = "paper",
        reference_path: ReferencePath | None = None,
        velocity_shaping: VelocityShaping | None = None,
    ) -> DesiredCurrentLaw:
        """The law with the step-1 gains of ``gains`` (an SPIDGains or a DesiredCurrentGains).

        Γ comes from the gains too (0 by default: the paper's law (12)).
        """
        return cls(
            regressor,
            target,
            k_p=gains.k_p,
            K_v=gains.K_v,
            K_I=gains.K_I,
            Lambda=gains.Lambda,
            alpha=gains.alpha,
            L_1=gains.L_1,
            L_2=gains.L_2,
            theta_J=np.asarray(theta_J, dtype=float),
            theta_K=np.asarray(theta_K, dtype=float),
            bounds=bounds,
            saturation=saturation,
            adapt=adapt,
            limit_avoidance=limit_avoidance,
            Gamma=gains.Gamma,
            torque_adaptation=torque_adaptation,
            reference_path=reference_path,
            velocity_shaping=velocity_shaping,
        )

    # ---------------------------------------------------------------------------- values

    @property
    def regressor(self) -> KinematicRegressorLike:
        """The kinematic regressor (structure only; no true parameters)."""
        return self._regressor

    @property
    def target(self) -> np.ndarray:
        """X_d (m,), read-only [m]."""
        return self._target

    @property
    def saturation(self) -> SaturationFunction:
        """The saturated function s(e)."""
        return self._saturation

    @property
    def bounds(self) -> ProjectionBounds:
        """The projection bounds (14)-(15)."""
        return self._bounds

    @property
    def adapt(self) -> bool:
        """Whether θ̂_J and θ̂_K adapt."""
        return self._adapt

    @property
    def limit_avoidance(self) -> LimitAvoidance | None:
        """The joint-limit barrier, or ``None``."""
        return self._barrier

    @property
    def reference_path(self) -> ReferencePath | None:
        """The moving set-point on a believed path (an extension), or ``None``: X_d constant."""
        return self._reference_path

    @property
    def velocity_shaping(self) -> VelocityShaping | None:
        """The metric-shaped velocity reference (an extension), or ``None``."""
        return None if self._shaping is None else self._shaping.shaping

    @property
    def torque_adaptation(self) -> str:
        """The law of θ̂_K: ``"paper"`` (13) or ``"complete"`` (13c) (:data:`TORQUE_ADAPTATIONS`)."""
        return self._torque_adaptation

    @property
    def complete_torque_gain(self) -> np.ndarray:
        """L₂ᶜ = L₂ θ̂_K(0)/k_p (n,), the gain of (13c) (read-only)."""
        return self._L_2_complete

    @property
    def slices(self) -> StepOneSlices:
        """Where v, z, θ̂_J, θ̂_K lie at the head of the state."""
        return self._slices

    @property
    def initial_head(self) -> np.ndarray:
        """``[v = 0, z = 0, θ̂_J(0), θ̂_K(0)]`` (3n + l,), and τ(0) = 0 with a path; read-only."""
        return self._initial_head

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the kinematic parameters θ_J (the regressor's)."""
        return self._parameter_names

    def gains(self) -> DesiredCurrentGains:
        """The gains, sized (n,) and (l,) (``L_1``, ``L_2`` ``None`` without adaptation)."""
        return DesiredCurrentGains(
            k_p=self._k_p,
            K_v=self._K_v,
            K_I=self._K_I,
            Lambda=self._Lambda,
            alpha=self._alpha,
            L_1=self._L_1 if self._adapt else None,
            L_2=self._L_2 if self._adapt else None,
            allow_zero_integral=bool(np.any(self._K_I == 0.0)),
            Gamma=self._Gamma,
        )

    @property
    def composite(self) -> bool:
        """Whether the composite kinematic term is on (adapting, some Γ entry > 0)."""
        return self._composite

    def estimate_info(self) -> tuple[EstimateInfo, EstimateInfo]:
        """θ̂_J and θ̂_K (:func:`step_one_estimate_info`)."""
        return step_one_estimate_info(self._n, self._l, self._bounds, adaptive=self._adapt)

    # --------------------------------------------------------------------------- the law

    def evaluate(
        self,
        measurement: Measurement,
        x: np.ndarray,
        derivative: np.ndarray,
        rate: bool = True,
    ) -> DesiredCurrent:
        """Evaluate (9)-(15) at a measurement; write the head's rates into ``derivative``.

        The hot path of a simulation (few NumPy calls, no validation;
        :func:`~rled_control.controllers.desired_current.step.evaluate`). Without adaptation
        every entry of ``derivative`` from θ̂_J's on is set to zero: the caller writes its own
        blocks after this call.

        Args:
            measurement: X (m,), q, q̇, I (n,).
            x: the controller state, whose head is ``[v, z, θ̂_J, θ̂_K]`` (then τ with a path).
            derivative: the controller's state-derivative buffer (same length as ``x``).
            rate: also compute İ_d (which needs dĴ/dt).

        Returns:
            :class:`DesiredCurrent`.
        """
        return evaluate(self, measurement, x, derivative, rate)

    def evaluate_many(
        self,
        X: np.ndarray,  # noqa: N803 (paper symbol)
        q: np.ndarray,
        qd: np.ndarray,
        v: np.ndarray,
        z: np.ndarray,
        theta_J: np.ndarray,
        theta_K: np.ndarray,
        rate: bool = True,
        tau: np.ndarray | None = None,
    ) -> DesiredCurrentBatch:
        """The law of :meth:`evaluate` on a batch of N samples, written plainly.

        Args:
            X: task positions (N, m). [m]
            q: joint positions (N, n).
            qd: joint velocities (N, n).
            v: filter states (N, n).
            z: integrals (N, n).
            theta_J: θ̂_J (N, l), already projected onto its bounds. [m]
            theta_K: θ̂_K (N, n), already projected. [N·m/A]
            rate: also compute İ_d.
            tau: the clock τ (N,), needed with a reference path.
        """
        return evaluate_many(self, X, q, qd, v, z, theta_J, theta_K, rate, tau)

    def projected(
        self,
        theta_J: np.ndarray,
        theta_K: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """θ̂_J and θ̂_K (any leading axes) projected onto their bounds, as the law uses them.

        An ODE solver may step the integrator's state past a bound by its tolerance; the
        law then uses the projection (:func:`~.desired_current.bounds.projected`).
        """
        return projected(theta_J, theta_K, self._bounds)

    def project_state(
        self,
        state: np.ndarray,
        rate: np.ndarray | None = None,
        rtol: float = 0.0,
        atol: float = 0.0,
    ) -> np.ndarray:
        """``state`` itself when θ̂_J and θ̂_K are inside their bounds, else a projected copy.

        With ``rate`` (the state's derivative), an estimate less than ``atol + rtol·|bound|``
        inside a bound whose rate pushes it out through the bound is moved onto it as well
        (why: :meth:`rled_control.controllers.base.Controller.project_state`;
        :func:`~.desired_current.bounds.project_state`).
        """
        return project_state(state, self._slices, self._bounds, rate, rtol, atol)

    def project_in_place(self, state: np.ndarray) -> None:
        """Clip θ̂_J into [θ_min, θ_max] and θ̂_K to ≥ theta_K_min in a state vector.

        The discrete counterpart of (14)-(15) after a forward-Euler step
        (:func:`~.desired_current.bounds.project_in_place`).
        """
        project_in_place(state, self._slices, self._bounds)
