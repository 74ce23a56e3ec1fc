r"""What a playback shows, sampled at the viewer's frame rate in real time scale.

A :class:`Playback` holds, for every animation frame, the joint vector and three points in the
base frame: the true tip :math:`h(q)`, the tip the controller *believes* in,
:math:`h(q, \hat\theta_J(t))` (eq. 7 with the current kinematic estimate), and the target
:math:`X_d`. Frames are spaced :math:`1/f` apart in playback time; playback time
:math:`\tau` and simulated time :math:`t` are related by the speed factor :math:`s`,

.. math::

    t = t_0 + s\,\tau, \qquad \tau \in [0,\ (t_N - t_0)/s],

so the animation lasts the simulated horizon divided by the speed factor; the last frame is
exactly at the horizon even when it does not fall on the :math:`1/f` grid. Joint angles and
estimates are interpolated linearly between the stored samples.

Task spaces with fewer than three axes (the paper's robot works in ``"xy"``) leave the markers'
other coordinates open: they are taken from the true tip, at the same frame for the believed
tip and at the last frame for the target, so that both markers lie on the plane the tip moves
in.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.results.record import RunRecord

Array = NDArray[np.float64]


class ResultLike(Protocol):
    """The fields of a :class:`rled_control.results.result.SimulationResult` a playback reads."""

    @property
    def t(self) -> Array:
        """Output times (N,) [s]."""

    @property
    def q(self) -> Array:
        """Joint positions (N, n) [rad or m]."""

    @property
    def estimates(self) -> Mapping[str, Array]:
        """The controller's estimates by name; ``theta_J`` (N, l) [m] when it has one."""

    @property
    def X_d(self) -> Array:  # noqa: N802 (paper symbol)
        """Target (m,) [m]."""

    @property
    def parameter_names(self) -> Sequence[str]:
        """Names of θ_J (l,)."""

    @property
    def record(self) -> RunRecord:
        """What was run (the arm to rebuild, the scenario's name)."""


class TipModel(Protocol):
    """The believed forward kinematics h(q, θ), e.g. a ``KinematicRegressor``."""

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the parameters θ (l,)."""

    def position(self, q: Array, theta: Array) -> Array:
        """Tip position on the task axes (m,) [m] at joints ``q`` and parameters ``theta``."""


@dataclass(frozen=True)
class Playback:
    """The frames of an animation, in the arm's base frame.

    Attributes:
        time: simulated time of each frame [s], shape (K,).
        frame_time: playback time of each frame [s], shape (K,), from 0 to :attr:`duration`.
        q: joint vector of each frame [rad or m], shape (K, n).
        tip: true tip position h(q) [m], shape (K, 3).
        believed_tip: h(q, θ̂_J(t)) [m], shape (K, 3); axes off the task space from :attr:`tip`.
        target: the target X_d [m], shape (3,); axes off the task space from the last tip.
        fps: frames per second of playback [1/s].
        speed: simulated seconds per playback second.
    """

    time: Array
    frame_time: Array
    q: Array
    tip: Array
    believed_tip: Array
    target: Array
    fps: float
    speed: float

    @property
    def duration(self) -> float:
        """Length of the animation [s]: the simulated horizon divided by :attr:`speed`."""
        return float(self.frame_time[-1])

    @property
    def n_frames(self) -> int:
        """Number of frames K."""
        return int(self.frame_time.shape[0])


#: The name of the kinematic estimate whose tip the playback shows as the believed one.
KINEMATIC_ESTIMATE = "theta_J"
#: most frames of one playback (about 9 h at 30 fps; each frame holds every link's transform)
MAX_FRAMES = 1_000_000


def arm_from_result(result: ResultLike) -> ArmModel:
    """Rebuild the arm of a result from its record (:meth:`ArmRecord.load`).

    Raises:
        UrdfNotFoundError: the URDF recorded in the result is gone (pass ``arm=...``).
    """
    return result.record.arm.load()


def believed_kinematics(result: ResultLike, arm: ArmModel) -> TipModel | None:
    """The kinematic regressor whose parameters are the result's θ_J (``parameter_names``).

    ``None`` when the run's controller has no kinematic estimate.
    """
    from rled_control.kinematics import KinematicRegressor

    if KINEMATIC_ESTIMATE not in result.estimates:
        return None
    names = tuple(result.parameter_names)
    regressor = KinematicRegressor(arm)
    if tuple(regressor.names) != names:
        regressor = KinematicRegressor(arm, parameters=names)
    return regressor


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidParameterError(name, value, "must be a finite number > 0")
    return value


def frame_times(horizon: float, fps: float, speed: float) -> Array:
    r"""Playback times of the frames: :math:`k/f` up to :math:`H/s`, the end included.

    Args:
        horizon: simulated duration H [s], ≥ 0.
        fps: frames per second f.
        speed: speed factor s.

    Raises:
        InvalidParameterError: fps or speed not finite and > 0, or more than
            :data:`MAX_FRAMES` frames (checked before any is built).
    """
    fps = _positive("fps", fps)
    speed = _positive("speed", speed)
    if not (math.isfinite(horizon) and horizon >= 0.0):
        raise InvalidParameterError("horizon", horizon, "must be finite and >= 0")
    duration = horizon / speed
    if duration == 0.0:
        return np.zeros(1)
    frames = duration * fps + 2.0
    if not frames <= MAX_FRAMES:
        raise InvalidParameterError(
            "fps",
            fps,
            f"the playback would have {frames:.3g} frames ({duration:.6g} s of animation at "
            f"{fps:g} frames per second); at most {MAX_FRAMES:,}: lower fps or raise speed",
        )
    # The grid k/f strictly before the end (to rounding), then the end itself.
    grid = np.arange(math.floor(duration * fps + 1e-9) + 1, dtype=float) / fps
    before_end = grid[1:][grid[1:] < duration - 1e-9 / fps]
    return np.concatenate([[0.0], before_end, [duration]])


def _interpolate(t_new: Array, t: Array, values: Array) -> Array:
    """Column-wise linear interpolation of ``values`` (N, k) at ``t_new``."""
    return np.column_stack([np.interp(t_new, t, values[:, j]) for j in range(values.shape[1])])


def sample_playback(
    result: ResultLike,
    arm: ArmModel,
    tip_model: TipModel | None,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
) -> Playback:
    """Sample a simulation result at the playback frames.

    Args:
        result: the simulation result (``t``, ``q``, ``estimates["theta_J"]``, ``X_d``).
        arm: the arm that produced it (true kinematics, for the tip and the meshes).
        tip_model: the believed kinematics h(q, θ), e.g. ``KinematicRegressor(arm)``; its
            ``names`` must be ``result.parameter_names``. ``None`` for a controller without
            a kinematic estimate (it uses the true kinematics): the believed tip is then the
            true one.
        fps: frames per second of playback.
        speed: speed factor (2 plays twice as fast as simulated time).

    Raises:
        InvalidParameterError: non-positive fps or speed, inconsistent array shapes, or the
            tip model's parameters are not the result's.
    """
    t = np.asarray(result.t, dtype=float)
    q = np.asarray(result.q, dtype=float)
    if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) < 0.0):
        raise InvalidParameterError("result.t", t.shape, "must be a non-empty increasing (N,)")
    if q.shape != (t.size, arm.n):
        raise InvalidParameterError("result.q", q.shape, f"must have shape ({t.size}, {arm.n})")
    names = tuple(result.parameter_names)
    estimate = result.estimates.get(KINEMATIC_ESTIMATE)
    theta = np.zeros((t.size, 0)) if estimate is None else np.asarray(estimate, dtype=float)
    if tip_model is not None and (
        tuple(tip_model.names) != names or theta.shape != (t.size, len(names))
    ):
        raise InvalidParameterError(
            "result.parameter_names",
            names,
            f"must match the believed kinematics' parameters {tuple(tip_model.names)} "
            f"and theta_J's columns (theta_J has shape {theta.shape})",
        )
    x_d = np.asarray(result.X_d, dtype=float).reshape(-1)
    axes = list(arm.task_axis_indices)
    if x_d.shape != (len(axes),):
        raise InvalidParameterError("result.X_d", x_d.shape, f"must have shape ({len(axes)},)")

    tau = frame_times(float(t[-1] - t[0]), fps, speed)
    time = t[0] + speed * tau
    time[-1] = min(time[-1], t[-1])
    q_frames = _interpolate(time, t, q)
    theta_frames = _interpolate(time, t, theta) if names else np.zeros((time.size, 0))

    tip = np.array([arm.full_position(qk) for qk in q_frames])
    believed = tip.copy()
    if tip_model is not None:
        for k in range(time.size):
            believed[k, axes] = tip_model.position(q_frames[k], theta_frames[k])
    target = tip[-1].copy()
    target[axes] = x_d
    return Playback(
        time=time,
        frame_time=tau,
        q=q_frames,
        tip=tip,
        believed_tip=believed,
        target=target,
        fps=float(fps),
        speed=float(speed),
    )
