r"""A reference on a believed path: the moving set-point of step 1 (an extension of the law).

The paper regulates to a constant :math:`X_d`. This part gives step 1 a reference that moves
along a joint path planned before the run on the *believed* kinematics
(:mod:`rled_control.design.path_planning`), and reaches :math:`X_d` at a finite time
:math:`T^*`, after which it stays there:

.. math::

    X_r(\tau) &= X_d + h(q_p(\tau), \theta_p) - h(q_p(T^*), \theta_p), \qquad
    \dot X_r(\tau) = \hat J(q_p(\tau), \theta_p)\, \dot q_p(\tau), \\
    e &= X - X_r(\tau), \qquad
    y = \dot q - \phi\, \dot q_p(\tau) + \alpha \left(p + p_N\right), \qquad
    p_N = k_N\, c(\tau) \left(I - \hat J^{+}\hat J\right)(q - q_p(\tau)),

with :math:`q_p` the planned joint path (:class:`JointTrajectory`), :math:`\theta_p` the
believed lengths it was planned on (:math:`\hat\theta_J(0)`), τ the controller's own clock
(a state, :math:`\dot\tau = 1`, τ(0) = 0), :math:`\phi \in \{0, 1\}` the feed-forward switch,
:math:`\hat J^{+} = \hat J^T(\hat J \hat J^T)^{-1}` the exact pseudo-inverse at the current
:math:`\hat J(q, \hat\theta_J)` (the null-space term only when n > m), and
:math:`c(\tau) = 1` for τ < T*, 0 after. The error rate the law estimates becomes
:math:`\hat{\dot e} = \hat J \dot q - \dot X_r(\tau)`; everything else in (9)-(15) and
(36)-(40) keeps its form (the force :math:`k_p p` uses the moving error; :math:`p_N` and the
feed-forward enter y only).

For τ ≥ T*: :math:`q_p(\tau) = q_p(T^*)` and :math:`\dot q_p = 0` exactly, so
:math:`X_r = X_d` and :math:`\dot X_r = 0` to the bit, c = 0, and the law is the paper's
(with the barrier and the composite term if they are on) from T* on. ``docs/DESIGN.md``
(section "A reference on a believed path") gives the Lyapunov argument before T*.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.errors import InvalidParameterError

__all__ = ["JointTrajectory", "ReferencePath"]


def _hermite(
    times: np.ndarray, positions: np.ndarray, velocities: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The cubic Hermite interpolant and its rate at the times ``tau`` (k,) → (k, n) each."""
    end = times[-1]
    clipped = np.clip(tau, times[0], end)
    segment = np.clip(np.searchsorted(times, clipped, side="right") - 1, 0, len(times) - 2)
    start = times[segment]
    width = times[segment + 1] - start
    s = ((clipped - start) / width)[:, None]
    h = width[:, None]
    q0, q1 = positions[segment], positions[segment + 1]
    v0, v1 = velocities[segment] * h, velocities[segment + 1] * h
    s2, s3 = s * s, s * s * s
    q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * v0
    q = q + (3 * s2 - 2 * s3) * q1 + (s3 - s2) * v1
    qd = (6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * v0
    qd = (qd + (6 * s - 6 * s2) * q1 + (3 * s2 - 2 * s) * v1) / h
    after = (tau >= end)[:, None]
    before = (tau <= times[0])[:, None]
    q = np.where(after, positions[-1], np.where(before, positions[0], q))
    qd = np.where(after | before, 0.0, qd)
    return q, qd


@dataclass(frozen=True)
class JointTrajectory:
    r"""A joint path in time: a cubic Hermite spline through knots :math:`(t_k, q_k, \dot q_k)`.

    On :math:`[t_k, t_{k+1}]`, with :math:`h = t_{k+1} - t_k` and
    :math:`s = (\tau - t_k)/h`,
    :math:`q(\tau) = (2s^3 - 3s^2 + 1) q_k + (s^3 - 2s^2 + s) h \dot q_k + (3s^2 - 2s^3) q_{k+1}
    + (s^3 - s^2) h \dot q_{k+1}`; before the first knot the path is :math:`q_0`, after the
    last (``end_time``, T*) it is :math:`q_K`, and its rate there is exactly 0. The compiled
    kernel evaluates the same formula (``kernel/reference_path.hpp``).

    Attributes:
        times: knot times (K,), K ≥ 2, strictly increasing, starting at 0. [s]
        positions: knot positions (K, n). [rad] or [m]
        velocities: knot rates (K, n); the first and last rows must be 0 (the path starts and
            ends at rest). [rad/s] or [m/s]
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    def __post_init__(self) -> None:
        times = np.array(self.times, dtype=float).reshape(-1)
        positions = np.array(self.positions, dtype=float)
        velocities = np.array(self.velocities, dtype=float)
        if len(times) < 2 or not np.all(np.isfinite(times)) or times[0] != 0.0:
            raise InvalidParameterError(
                "times", times.tolist(), "give at least 2 finite knot times, the first 0"
            )
        if not np.all(np.diff(times) > 0.0):
            raise InvalidParameterError("times", times.tolist(), "must be strictly increasing")
        if positions.ndim != 2 or positions.shape[0] != len(times):
            raise InvalidParameterError(
                "positions", list(positions.shape), f"must be ({len(times)}, n): one row a knot"
            )
        if velocities.shape != positions.shape:
            raise InvalidParameterError(
                "velocities", list(velocities.shape), f"must be {list(positions.shape)}"
            )
        if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities))):
            raise InvalidParameterError("positions", "non-finite", "must be finite")
        if np.any(velocities[0] != 0.0) or np.any(velocities[-1] != 0.0):
            raise InvalidParameterError(
                "velocities", "first or last row non-zero", "the path starts and ends at rest"
            )
        for name, value in (("times", times), ("positions", positions), ("velocities", velocities)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def end_time(self) -> float:
        """T*, the time the path arrives (its last knot), in s."""
        return float(self.times[-1])

    @property
    def dof(self) -> int:
        """n, the number of joints."""
        return int(self.positions.shape[1])

    def evaluate(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """q_p(τ) and q̇_p(τ), each (n,)."""
        q, qd = _hermite(self.times, self.positions, self.velocities, np.array([float(tau)]))
        return q[0], qd[0]

    def evaluate_many(self, tau: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """q_p and q̇_p at the times ``tau`` (k,), each (k, n)."""
        return _hermite(
            self.times, self.positions, self.velocities, np.asarray(tau, dtype=float).reshape(-1)
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain lists (for YAML and JSON)."""
        return {
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "velocities": self.velocities.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> JointTrajectory:
        """The inverse of :meth:`to_dict`."""
        return cls(
            np.asarray(data["times"], dtype=float),
            np.asarray(data["positions"], dtype=float),
            np.asarray(data["velocities"], dtype=float),
        )


@dataclass(frozen=True)
class ReferencePath:
    """The moving set-point of step 1 (module docstring): the path and its switches.

    Attributes:
        trajectory: q_p(τ), the planned joint path.
        theta_J: θ_p, the believed lengths the path was planned on (l,). [m]
        feed_forward: φ: subtract q̇_p(τ) in y.
        null_space_gain: k_N ≥ 0, the pull toward q_p(τ) in the null space of Ĵ (used only when
            n > m; 0 turns it off). In the units of p per unit of joint error.
    """

    trajectory: JointTrajectory
    theta_J: np.ndarray
    feed_forward: bool = True
    null_space_gain: float = 0.0

    def __post_init__(self) -> None:
        theta = np.array(self.theta_J, dtype=float).reshape(-1)
        if not np.all(np.isfinite(theta)):
            raise InvalidParameterError("theta_J", theta.tolist(), "must be finite")
        gain = float(self.null_space_gain)
        if not (np.isfinite(gain) and gain >= 0.0):
            raise InvalidParameterError("null_space_gain", gain, "must be finite and ≥ 0")
        theta.setflags(write=False)
        object.__setattr__(self, "theta_J", theta)
        object.__setattr__(self, "null_space_gain", gain)
        object.__setattr__(self, "feed_forward", bool(self.feed_forward))

    @property
    def end_time(self) -> float:
        """T*, in s."""
        return self.trajectory.end_time

    def to_dict(self) -> dict[str, Any]:
        """Plain lists (for YAML and JSON), the keys of the scenario's ``reference_path``."""
        return {
            "knots": self.trajectory.to_dict(),
            "theta_J": self.theta_J.tolist(),
            "feed_forward": self.feed_forward,
            "null_space_gain": self.null_space_gain,
        }
