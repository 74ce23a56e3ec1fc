r"""The oracle baseline: Takegaki & Arimoto's task-space PD [18] with the exact model.

**This controller reads the true model.** It is the reference a law with uncertain
kinematics is measured against: it knows the arm's exact Jacobian :math:`J(q)`, its exact
gravity :math:`g(q)` and the motors' exact torque constants :math:`K_N`. With
:math:`e = X - X_d`, the transposed-Jacobian PD with gravity compensation of Takegaki and
Arimoto, in its saturated form (the gradient of the potential :math:`\sum_i S_i(e_i)` of the
paper's (16) in place of :math:`e`, as in Arimoto's SP-D [30]; ``saturation=None`` gives the
plain :math:`e`):

.. math::

    \tau_d &= -J^T(q)\, K_p\, s(e) - K_d\, \dot q + g(q) \qquad \text{([18])} \\
    I_d &= K_N^{-1} \tau_d

With the joint-limit barrier of :mod:`rled_control.controllers.parts.limit_avoidance` (an extension,
as for
SP-ID), its gradient joins the task pull at the stiffness :math:`\bar k_p = \max_i K_{p,i}`:
:math:`\tau_d \mathrel{-}= \bar k_p \nabla\mathcal B(q)` (a potential's gradient again, so the
torque-level argument below holds with :math:`\bar k_p \mathcal B` added to the energy).

then the PI current loop of :mod:`rled_control.controllers.parts.current_loop`,
:math:`u = K_{Pc}(I_d - I) + K_{Ic}\xi + \hat K_E \dot q`, :math:`\dot\xi = I_d - I`, tuned from
the same initial actuator estimates :math:`\hat L, \hat R, \hat K_E` as the other laws (the
oracle knows the mechanics, not the motors' electrical constants). At the torque level
(:math:`I = I_d`), for any positive diagonal :math:`K_p, K_d`, the energy
:math:`\tfrac12 \dot q^T M \dot q + \sum_i k_{p,i} S_i(e_i)` decreases by
:math:`\dot q^T (B + K_d) \dot q`, so q̇ → 0 and, by LaSalle, the arm converges to the set of
rests :math:`J^T(q) K_p s(e) = 0`. That set holds e = 0, and also every configuration where
:math:`K_p s(e)` lies in the null space of :math:`J^T(q)`, i.e. singular ones with e ≠ 0: on
the paper robot with the paper's target, q = (0.8336, −0.1638) rad is such a rest with
‖e‖ = 0.302 m (issue 22; ``tests/test_lyapunov.py``). So the goal is asymptotically stable
(locally, where J is full rank) and the convergence is global only to that set, not to the
goal; no claim of global asymptotic stability of e = 0 is made.

State: ``[ξ]`` (n). The constructor takes the true
:class:`~rled_control.plant.rled_plant.RLEDPlant`; the scenario registers this type with
``reads_true_model``, the only one that does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.parts.current_loop import CurrentLoopCascade, PICurrentLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.parameters import diagonal_gain, jsonable, sized, vector
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

if TYPE_CHECKING:
    from rled_control.plant.rled_plant import RLEDPlant

__all__ = ["TakegakiArimotoGains", "TakegakiArimotoPD", "TakegakiArimotoState"]


@dataclass(frozen=True, eq=False)
class TakegakiArimotoGains:
    """The PD gains of [18] (diagonal; a scalar means every axis or joint).

    Attributes:
        K_p: task-space stiffness, one per task axis (m,) or a scalar. [N/m]
        K_d: joint damping, one per joint (n,) or a scalar. [N·m·s/rad]

    Raises:
        InvalidParameterError: a gain not positive and finite (named).
    """

    K_p: np.ndarray
    K_d: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_p", diagonal_gain("K_p", self.K_p))
        object.__setattr__(self, "K_d", diagonal_gain("K_d", self.K_d))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able gains."""
        return {"K_p": jsonable(self.K_p), "K_d": jsonable(self.K_d)}


class TakegakiArimotoState(NamedTuple):
    """The oracle's state.

    Attributes:
        current_integral: ξ = ∫(I_d − I) dt of the PI loop (n,). [A·s]
    """

    current_integral: np.ndarray


class TakegakiArimotoPD(CurrentLoopCascade):
    """Takegaki & Arimoto's PD with the exact J, g, K_N, tracked by a PI current loop.

    **Reads the true model** (module docstring): an oracle for the comparison tables.

    Args:
        plant: the true plant; the law reads its arm's J(q), g(q) and its motors' K_N.
        target: X_d (m,). [m]
        gains: K_p (task axes) and K_d (joints).
        current_loop: the PI loop (tuned from the estimates L̂, R̂, K̂_E, not the truth).
        saturation: s(e) in place of e, or ``None`` for the plain PD.
        limit_avoidance: the joint-limit barrier (an extension), or ``None``.

    Raises:
        InvalidParameterError: wrong sizes (named), a target of the wrong shape.
    """

    name = "ta_pd"

    def __init__(
        self,
        plant: RLEDPlant,
        target: ArrayLike,
        gains: TakegakiArimotoGains,
        current_loop: PICurrentLoop,
        saturation: SaturationFunction | None = None,
        limit_avoidance: LimitAvoidance | None = None,
    ) -> None:
        arm = plant.arm
        n, m = arm.n, arm.m
        if not isinstance(gains, TakegakiArimotoGains):
            raise InvalidParameterError("gains", gains, "must be a TakegakiArimotoGains")
        if saturation is not None and not isinstance(saturation, SaturationFunction):
            raise InvalidParameterError(
                "saturation", saturation, "must be a SaturationFunction or None (plain e)"
            )
        target_array = vector("target", target)
        if target_array.shape != (m,):
            raise InvalidParameterError(
                "target", target, f"must have shape ({m},) (task axes '{arm.task_axes}')"
            )
        if isinstance(current_loop, PICurrentLoop) and current_loop.n != n:
            raise InvalidParameterError("current_loop", current_loop.n, f"must have n = {n}")
        self._K_p = sized("K_p", gains.K_p, m, f"m = {m} task axes '{arm.task_axes}'")
        self._K_d = sized("K_d", gains.K_d, n, f"n = {n} joints")
        if limit_avoidance is not None and (
            not isinstance(limit_avoidance, LimitAvoidance) or limit_avoidance.n != n
        ):
            raise InvalidParameterError(
                "limit_avoidance", limit_avoidance, f"must be a LimitAvoidance for n = {n}"
            )
        self._barrier = limit_avoidance
        self._barrier_stiffness = float(np.max(self._K_p))
        self._gains = gains
        self._saturation = saturation
        self._arm = arm  # the oracle's privilege
        self._torque_constant = np.array(plant.actuators.torque_constant, dtype=float)
        self._n, self._m = n, m
        super().__init__(current_loop, target_array, np.zeros(0))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def saturation(self) -> SaturationFunction | None:
        """s(e), or ``None`` (the plain e)."""
        return self._saturation

    def settings(self) -> dict[str, Any]:
        """Gains, saturation, the current loop, and that it reads the true model."""
        return {
            "gains": self._gains.to_dict(),
            "saturation": None if self._saturation is None else self._saturation.to_dict(),
            "current_loop": self.current_loop.to_dict(),
            "limit_avoidance": None if self._barrier is None else self._barrier.to_dict(),
            "reads_true_model": True,
        }

    def desired_torque(self, measurement: Measurement) -> np.ndarray:
        """τ_d = −Jᵀ(q) K_p s(e) − K_d q̇ + g(q) (− k̄_p ∇𝓑) with the exact J and g [N·m]."""
        q = measurement.q
        error = measurement.X - self.target
        pulled = error if self._saturation is None else self._saturation.s(error)
        jacobian = self._arm.jacobian(q)
        gravity = self._arm.gravity_torque(q)
        torque = -(self._K_p * pulled).dot(jacobian) - self._K_d * measurement.qd + gravity
        if self._barrier is not None and self._barrier.inside_zone(q):
            torque -= self._barrier_stiffness * self._barrier.terms(q).gradient
        return np.asarray(torque)

    def desired_current(
        self, measurement: Measurement, state: np.ndarray, derivative: np.ndarray
    ) -> np.ndarray:
        """I_d = K_N⁻¹ τ_d (the law has no state of its own)."""
        return self.desired_torque(measurement) / self._torque_constant

    def desired_current_many(
        self,
        X: np.ndarray,  # noqa: N803
        q: np.ndarray,
        qd: np.ndarray,
        states: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """I_d (N, n) for a batch, and the law's (empty) state rates (N, 0)."""
        count = q.shape[0]
        torque = np.array(
            [
                self.desired_torque(Measurement(X[i], q[i], qd[i], np.zeros(self._n)))
                for i in range(count)
            ]
        ).reshape(count, self._n)
        return torque / self._torque_constant, np.zeros((count, 0))

    def unpack_state(self, state: np.ndarray) -> TakegakiArimotoState:
        """The state as its one block.

        Raises:
            InvalidParameterError: wrong shape.
        """
        x = np.asarray(state, dtype=float)
        if x.shape != (self.state_size,):
            raise InvalidParameterError(
                "state", state, f"controller state must have shape ({self.state_size},)"
            )
        return TakegakiArimotoState(x)

    def __repr__(self) -> str:
        return (
            f"TakegakiArimotoPD(n={self._n}, target={self.target.tolist()}, "
            f"K_p={self._K_p.tolist()}, K_d={self._K_d.tolist()}, reads the true model)"
        )
