r"""A baseline: the paper's step 1 with its adaptation, then a PI current loop (no step 2).

The desired current is Liu & Poignet's, with the adaptive Jacobian and torque constant
(:class:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw`), :math:`e = X - X_d`:

.. math::

    I_d &= -\hat K_N^{-1}\left(\hat J^T(q) K_p s(e) + K_v v + K_I z\right), \quad
        \dot z = y \qquad (9) \\
    \dot v &= -\Lambda v + \dot q + \alpha \hat J^T(q) s(e) \qquad (10) \\
    y &= \dot q + \alpha \hat J^T(q) s(e) \qquad (11) \\
    \dot{\hat\theta}_J &= \Phi_1 L_1 Y_J^T(q, \dot q) s(e) \qquad (12) \\
    \dot{\hat\theta}_K &= -\Phi_2 L_2 \operatorname{diag}(\dot q) \hat J^T(q) s(e)
        \qquad (13)

with the projections (14)-(15); and instead of the paper's voltage (36)-(40), the
conventional PI current loop of :mod:`rled_control.controllers.parts.current_loop`:

.. math::

    u = K_{Pc}(I_d - I) + K_{Ic}\,\xi + \hat K_E \dot q, \qquad \dot\xi = I_d - I .

The design ignores the electrical dynamics: :math:`I_d` is the torque-level law of the rigid
arm, whose stability the paper's Lemma shows for :math:`\tilde I = 0`, as the task-space
adaptive-Jacobian laws of [27] and [28] are designed at the torque level, and the current
loop is trusted to deliver it. What that costs when the motors' electrical time constant is
not small against the mechanical loop is what ``rled-control compare`` measures.

State (4n + l): ``[v, z, θ̂_J, θ̂_K, ξ]`` (:class:`CascadeState`). The controller is built
from the regressor's structure, the target and its own gains and estimates; it cannot reach
the plant or the true arm.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import EstimateInfo
from rled_control.controllers.desired_current.law import DesiredCurrentGains, DesiredCurrentLaw
from rled_control.controllers.parts.current_loop import CurrentLoopCascade, PICurrentLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.controllers.spid.law import SPIDBounds
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

__all__ = ["AdaptiveJacobianCascade", "CascadeState"]


class CascadeState(NamedTuple):
    """The state of a step-1 cascade split into its blocks (views into the state vector).

    Attributes:
        v: filtered velocity of eq. (10) (n,).
        z: integral ∫y of eq. (9) (n,).
        theta_J: kinematic estimate θ̂_J (l,). [m]
        theta_K: diagonal of K̂_N (n,). [N·m/A]
        current_integral: ξ = ∫(I_d − I) dt of the PI loop (n,). [A·s]
    """

    v: np.ndarray
    z: np.ndarray
    theta_J: np.ndarray
    theta_K: np.ndarray
    current_integral: np.ndarray


class AdaptiveJacobianCascade(CurrentLoopCascade):
    """The paper's step 1, (9)-(15), tracked by a PI current loop (module docstring).

    Args:
        regressor: the kinematic regressor (structure only).
        target: X_d (m,). [m]
        gains: the step-1 gains; ``L_1`` and ``L_2`` are needed when ``adapt``.
        theta_J: θ̂_J(0) (l,), inside ``bounds``. [m]
        theta_K: θ̂_K(0), a scalar or (n,). [N·m/A]
        bounds: the projection bounds (14)-(15).
        current_loop: the PI loop (:meth:`PICurrentLoop.tuned` from L̂, R̂, K̂_E).
        saturation: s(e) (default tanh).
        limit_avoidance: the joint-limit barrier (an extension of step 1), or ``None``.
        adapt: False freezes θ̂_J and θ̂_K at their initial values.

    Raises:
        InvalidParameterError: wrong sizes (named), a loop for another number of joints.
        OutsideBoundsError: θ̂_J(0) outside its bounds, θ̂_K(0) below theta_K_min.
    """

    name = "adaptive_jacobian_cascade"

    def __init__(
        self,
        regressor: KinematicRegressorLike,
        target: ArrayLike,
        gains: DesiredCurrentGains,
        theta_J: ArrayLike,
        theta_K: ArrayLike,
        bounds: SPIDBounds,
        current_loop: PICurrentLoop,
        saturation: SaturationFunction | None = None,
        limit_avoidance: LimitAvoidance | None = None,
        adapt: bool = True,
    ) -> None:
        if not isinstance(gains, DesiredCurrentGains):
            raise InvalidParameterError("gains", gains, "must be a DesiredCurrentGains")
        self._desired = DesiredCurrentLaw.from_gains(
            regressor,
            target,
            gains,
            theta_J=theta_J,
            theta_K=theta_K,
            bounds=bounds,
            saturation=saturation,
            adapt=adapt,
            limit_avoidance=limit_avoidance,
        )
        if isinstance(current_loop, PICurrentLoop) and current_loop.n != int(regressor.n):
            raise InvalidParameterError(
                "current_loop", current_loop.n, f"must have n = {regressor.n} joints"
            )
        super().__init__(current_loop, self._desired.target, self._desired.initial_head)
        self._gains = gains
        self._n = int(regressor.n)

    # ------------------------------------------------------------------------ describing

    @property
    def desired_current_law(self) -> DesiredCurrentLaw:
        """Step 1 (its gains, estimates' bounds, saturation, barrier)."""
        return self._desired

    @property
    def regressor(self) -> KinematicRegressorLike:
        """The kinematic regressor (structure only)."""
        return self._desired.regressor

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the kinematic parameters θ̂_J has one entry per (the regressor's)."""
        return self._desired.parameter_names

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """θ̂_J and θ̂_K (adapted by (12)-(13), or frozen)."""
        return self._desired.estimate_info()

    def settings(self) -> dict[str, Any]:
        """Gains, initial θ̂_J, θ̂_K, bounds, saturation, the barrier and the current loop."""
        desired = self._desired
        head = desired.initial_head
        sl = desired.slices
        barrier = desired.limit_avoidance
        return {
            "gains": desired.gains().to_dict(),
            "initial_estimates": {
                "theta_J": head[sl.theta_J].tolist(),
                "theta_K": head[sl.theta_K].tolist(),
            },
            "bounds": {
                "theta_J_min": desired.bounds.theta_J_min.tolist(),
                "theta_J_max": desired.bounds.theta_J_max.tolist(),
                "theta_K_min": float(desired.bounds.theta_K_min),
            },
            "saturation": desired.saturation.to_dict(),
            "adapt": desired.adapt,
            "limit_avoidance": None if barrier is None else barrier.to_dict(),
            "current_loop": self.current_loop.to_dict(),
        }

    def frozen(self) -> AdaptiveJacobianCascade:
        """The same cascade with θ̂_J and θ̂_K frozen at their initial values."""
        desired = self._desired
        sl = desired.slices
        return AdaptiveJacobianCascade(
            desired.regressor,
            desired.target,
            self._gains,
            desired.initial_head[sl.theta_J],
            desired.initial_head[sl.theta_K],
            SPIDBounds(
                desired.bounds.theta_J_min,
                desired.bounds.theta_J_max,
                desired.bounds.theta_K_min,
            ),
            self.current_loop,
            saturation=desired.saturation,
            limit_avoidance=desired.limit_avoidance,
            adapt=False,
        )

    # ---------------------------------------------------------------------------- the law

    def desired_current(
        self, measurement: Measurement, state: np.ndarray, derivative: np.ndarray
    ) -> np.ndarray:
        """I_d of (9); the rates of v, z, θ̂_J, θ̂_K by (10)-(15) into ``derivative``."""
        return self._desired.evaluate(measurement, state, derivative, rate=False).desired_current

    def desired_current_many(
        self,
        X: np.ndarray,  # noqa: N803
        q: np.ndarray,
        qd: np.ndarray,
        states: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """I_d (N, n) and the rates of [v, z, θ̂_J, θ̂_K] (N, 3n + l) for a batch."""
        blocks = self.estimates_many(states)
        batch = self._desired.evaluate_many(
            X, q, qd, blocks.v, blocks.z, blocks.theta_J, blocks.theta_K, rate=False
        )
        rates = np.concatenate((batch.v_dot, batch.y, batch.theta_J_dot, batch.theta_K_dot), axis=1)
        return batch.desired_current, rates

    def unpack_state(self, state: np.ndarray) -> CascadeState:
        """Split a state (state_size,) into views of its blocks.

        Raises:
            InvalidParameterError: wrong shape.
        """
        x = np.asarray(state, dtype=float)
        if x.shape != (self.state_size,):
            raise InvalidParameterError(
                "state", state, f"controller state must have shape ({self.state_size},)"
            )
        sl = self._desired.slices
        return CascadeState(
            x[sl.v], x[sl.z], x[sl.theta_J], x[sl.theta_K], x[self.law_state_size :]
        )

    def unpack_state_many(self, states: np.ndarray) -> CascadeState:
        """Split a batch of states (N, state_size) into (N, ·) views of the blocks."""
        x = np.asarray(states, dtype=float)
        sl = self._desired.slices
        return CascadeState(
            x[:, sl.v], x[:, sl.z], x[:, sl.theta_J], x[:, sl.theta_K], x[:, self.law_state_size :]
        )

    def estimates_many(self, states: np.ndarray) -> CascadeState:
        """The blocks of a batch, θ̂_J and θ̂_K projected onto their bounds as the law uses them."""
        blocks = self.unpack_state_many(states)
        theta_J, theta_K = self._desired.projected(blocks.theta_J, blocks.theta_K)
        return blocks._replace(theta_J=theta_J, theta_K=theta_K)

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
        """One forward-Euler step, θ̂_J and θ̂_K clipped back into their bounds (14)-(15)."""
        new = state + dt * state_derivative
        self._desired.project_in_place(new)
        return new

    def __repr__(self) -> str:
        desired = self._desired
        return (
            f"{type(self).__name__}(n={self._n}, target={desired.target.tolist()}, "
            f"adapt={desired.adapt}, saturation={desired.saturation!r})"
        )
