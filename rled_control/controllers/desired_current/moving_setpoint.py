r"""The moving set-point of step 1 evaluated for the law's step and batch forms (an extension).

A :class:`~rled_control.controllers.parts.reference_path.ReferencePath` bound to the law's
regressor and target: at the controller's clock τ it gives

.. math::

    X_r(\tau) = X_d + \left(h(q_p(\tau), \theta_p) - h(q_p(T^*), \theta_p)\right), \qquad
    \dot X_r(\tau) = \hat J(q_p(\tau), \theta_p)\, \dot q_p(\tau),

and the null-space pull :math:`k_N (I - \hat J^{+}\hat J)(q - q_p(\tau))` computed as
:math:`k_N\,(d - \hat J^T (\hat J \hat J^T)^{-1} \hat J d)`, :math:`d = q - q_p(\tau)` (the
projector is never formed). The equations and where each term enters the law are in
:mod:`rled_control.controllers.parts.reference_path`; the step form
(:mod:`~rled_control.controllers.desired_current.step`) and the batch form
(:mod:`~rled_control.controllers.desired_current.batch`) use what this module returns, the
oracle (:mod:`~rled_control.controllers.desired_current.reference`) writes it again plainly.

For τ ≥ T* nothing is returned (:meth:`MovingSetpoint.at` gives ``None``,
:meth:`~MovingSetpoint.many` marks the row): the forms then run the paper's arithmetic
unchanged, so from T* on the law with a path is the law without one to the bit (X_r = X_d,
Ẋ_r = 0, c = 0 exactly).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rled_control.controllers.parts.reference_path import ReferencePath
from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.errors import InvalidParameterError

__all__ = ["MovingSetpoint", "SetpointSample", "check_reference_path"]


def check_reference_path(path: ReferencePath | None, n: int, l: int) -> None:  # noqa: E741
    """Refuse a reference path that is not one, or is for another n joints or l parameters.

    Raises:
        InvalidParameterError: naming ``reference_path`` and what it must be.
    """
    if path is None:
        return
    if not isinstance(path, ReferencePath):
        raise InvalidParameterError(
            "reference_path",
            path,
            "must be a rled_control.controllers.parts.reference_path.ReferencePath",
        )
    if path.trajectory.dof != n:
        raise InvalidParameterError(
            "reference_path",
            f"a path of {path.trajectory.dof} joints",
            f"must have n = {n} joints (its knots' positions: one column a joint)",
        )
    if path.theta_J.shape != (l,):
        raise InvalidParameterError(
            "reference_path.theta_J",
            path.theta_J.tolist(),
            f"must have l = {l} entries (the regressor's kinematic parameters)",
        )


class SetpointSample(NamedTuple):
    """The moving set-point at one time (or a batch: a leading axis on each field).

    Attributes:
        position: X_r(τ) (m,). [m]
        velocity: Ẋ_r(τ) (m,). [m/s]
        joints: q_p(τ) (n,).
        joint_rates: q̇_p(τ) (n,).
    """

    position: np.ndarray
    velocity: np.ndarray
    joints: np.ndarray
    joint_rates: np.ndarray


class MovingSetpoint:
    """A reference path bound to the law's regressor and X_d (module docstring).

    Args:
        path: the reference path.
        regressor: the law's kinematic regressor (h and Ĵ of the believed chain).
        target: X_d (m,). [m]
    """

    def __init__(
        self, path: ReferencePath, regressor: KinematicRegressorLike, target: np.ndarray
    ) -> None:
        self.path = path
        self.end_time = path.end_time
        self.feed_forward = path.feed_forward
        #: k_N when the null-space term acts (n > m and k_N > 0), else 0.
        self.null_space_gain = path.null_space_gain if int(regressor.n) > int(regressor.m) else 0.0
        self._position = regressor.position
        self._jacobian = regressor.jacobian
        self._target = target
        q_end, _ = path.trajectory.evaluate(self.end_time)
        self._end_position = np.asarray(self._position(q_end, path.theta_J), dtype=float)

    def at(self, tau: float) -> SetpointSample | None:
        """X_r, Ẋ_r, q_p, q̇_p at τ < T*; ``None`` for τ ≥ T* (the paper's law from there)."""
        if not tau < self.end_time:
            return None
        theta = self.path.theta_J
        q_p, q_p_dot = self.path.trajectory.evaluate(tau)
        X_r = self._target + (self._position(q_p, theta) - self._end_position)
        X_r_dot = self._jacobian(q_p, theta).dot(q_p_dot)
        return SetpointSample(X_r, X_r_dot, q_p, q_p_dot)

    def many(self, tau: np.ndarray) -> tuple[np.ndarray, SetpointSample]:
        """For a batch of times (k,): the rows before T* (a mask) and the set-point at those.

        Returns:
            ``(before, sample)``: ``before`` (k,) is τ < T*; ``sample`` has one row per
            ``True`` entry of it.
        """
        tau = np.asarray(tau, dtype=float).reshape(-1)
        before = tau < self.end_time
        theta = self.path.theta_J
        q_p, q_p_dot = self.path.trajectory.evaluate_many(tau[before])
        count = len(q_p)
        m = self._target.size
        h = np.array([self._position(q_p[i], theta) for i in range(count)]).reshape(count, m)
        J = np.array([self._jacobian(q_p[i], theta) for i in range(count)])
        J = J.reshape(count, m, q_p.shape[1])
        X_r = self._target + (h - self._end_position)
        X_r_dot = np.einsum("kmn,kn->km", J, q_p_dot)
        return before, SetpointSample(X_r, X_r_dot, q_p, q_p_dot)

    def null_space_pull(self, J: np.ndarray, q: np.ndarray, q_p: np.ndarray) -> np.ndarray:
        r"""k_N (I − Ĵ⁺Ĵ)(q − q_p) at one sample (J (m, n)) or a batch (J (k, m, n)).

        Only called when :attr:`null_space_gain` > 0 (n > m).
        """
        d = q - q_p
        if J.ndim == 2:
            Jd = J.dot(d)
            back = np.linalg.solve(J.dot(J.T), Jd).dot(J)  # Ĵᵀ(ĴĴᵀ)⁻¹Ĵ d
        else:
            Jd = np.einsum("kmn,kn->km", J, d)
            JJt = np.einsum("kmn,kpn->kmp", J, J)
            back = np.einsum("kmn,km->kn", J, np.linalg.solve(JJt, Jd[..., None])[..., 0])
        pull: np.ndarray = self.null_space_gain * (d - back)
        return pull
