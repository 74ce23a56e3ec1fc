r"""Time along the path: ruckig's jerk-limited rest-to-rest segments, sampled as Hermite knots.

Each segment between two waypoints is a rest-to-rest motion computed by ruckig (community
version, offline ``Ruckig.calculate``) under the per-joint velocity, acceleration and jerk
limits of :class:`~.limits.PathLimits`, with **phase synchronisation** (``Synchronization.
Phase``): every joint's profile is the same shape scaled to its distance, so the motion stays
on the straight segment in joint space that was checked. The segments follow one another,
each starting at rest where the last ended.

The trajectory is sampled into :class:`~rled_control.controllers.parts.reference_path.
JointTrajectory` knots: in each segment at :data:`KNOT_RATE` knots per second or more (evenly
spaced, both ends included), positions and velocities from ruckig; the velocity at each
waypoint (and so the first and the last) is exactly 0 and the last knot is exactly the goal.
ruckig runs with the limits times :data:`LIMIT_SHARE`, so that the cubic Hermite interpolant
between the knots, whose rates differ slightly from ruckig's, stays within the full limits;
:func:`interpolant_rates` measures the interpolant's own largest velocity and acceleration.
"""

from __future__ import annotations

import numpy as np

from rled_control.controllers.parts.reference_path import JointTrajectory
from rled_control.design.path_planning.limits import PathLimits

__all__ = ["KNOT_RATE", "LIMIT_SHARE", "interpolant_rates", "time_parametrise"]

#: Knots per second of trajectory (at least) [1/s].
KNOT_RATE = 50.0  # [1/s]
#: Share of each rate limit given to ruckig [-]: the interpolant's accelerations differ from
#: ruckig's by O(h × jerk) between knots h apart.
LIMIT_SHARE = 0.9


def _segment(start: np.ndarray, end: np.ndarray, limits: PathLimits) -> object:
    from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

    n = start.size
    planner = Ruckig(n)
    request = InputParameter(n)
    request.current_position = start.tolist()
    request.current_velocity = [0.0] * n
    request.current_acceleration = [0.0] * n
    request.target_position = end.tolist()
    request.target_velocity = [0.0] * n
    request.target_acceleration = [0.0] * n
    request.max_velocity = (LIMIT_SHARE * limits.velocity).tolist()
    request.max_acceleration = (LIMIT_SHARE * limits.acceleration).tolist()
    request.max_jerk = (LIMIT_SHARE * limits.jerk).tolist()
    request.synchronization = Synchronization.Phase
    trajectory = Trajectory(n)
    result = planner.calculate(request, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise RuntimeError(f"ruckig could not time the segment: {result}")  # pragma: no cover
    return trajectory


def time_parametrise(waypoints: np.ndarray, limits: PathLimits) -> JointTrajectory:
    """The knots of the module docstring through ``waypoints`` (k, n), k ≥ 2.

    A path whose waypoints all coincide (q0 already at the goal) gets two knots, 1/KNOT_RATE
    apart, both at rest.
    """
    times: list[float] = [0.0]
    positions: list[np.ndarray] = [np.array(waypoints[0], dtype=float)]
    velocities: list[np.ndarray] = [np.zeros(waypoints.shape[1])]
    clock = 0.0
    for start, end in zip(waypoints[:-1], waypoints[1:], strict=True):
        if np.array_equal(start, end):
            continue
        trajectory = _segment(start, end, limits)
        duration = float(trajectory.duration)  # type: ignore[attr-defined]
        count = max(2, int(np.ceil(duration * KNOT_RATE)))
        for k in range(1, count + 1):
            t = duration * k / count
            position, velocity, _ = trajectory.at_time(t)  # type: ignore[attr-defined]
            times.append(clock + t)
            positions.append(np.array(position, dtype=float))
            velocities.append(np.array(velocity, dtype=float))
        positions[-1] = np.array(end, dtype=float)  # the waypoint exactly, at rest
        velocities[-1] = np.zeros(waypoints.shape[1])
        clock += duration
    if len(times) == 1:
        times.append(1.0 / KNOT_RATE)
        positions.append(positions[0].copy())
        velocities.append(np.zeros(waypoints.shape[1]))
    return JointTrajectory(np.array(times), np.array(positions), np.array(velocities))


def interpolant_rates(trajectory: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    r"""The Hermite interpolant's largest |q̇_j| and |q̈_j| over the whole path, each (n,).

    On a segment the velocity is quadratic in s, so its extreme is at an end or at its
    vertex; the acceleration is linear in s, so its extreme is at an end: both are exact.
    """
    t, q, v = trajectory.times, trajectory.positions, trajectory.velocities
    h = np.diff(t)[:, None]
    dq = q[1:] - q[:-1]
    v0, v1 = v[:-1], v[1:]
    # q'(s)/h with s in [0, 1]: a s² + b s + c
    a = -6.0 * dq / h + 3.0 * (v0 + v1)
    b = 6.0 * dq / h - 4.0 * v0 - 2.0 * v1
    c = v0
    speed = np.maximum(np.abs(v0), np.abs(v1))
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(a != 0.0, -b / (2.0 * a), -1.0)
    inside = (vertex > 0.0) & (vertex < 1.0)
    at_vertex = np.abs(a * vertex**2 + b * vertex + c)
    speed = np.where(inside, np.maximum(speed, at_vertex), speed)
    # q''(s) = (2 a s + b) / h: at s = 0 and s = 1
    acceleration = np.maximum(np.abs(b), np.abs(2.0 * a + b)) / h
    return speed.max(axis=0), acceleration.max(axis=0)
