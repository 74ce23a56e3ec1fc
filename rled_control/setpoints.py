r"""A regulation through a sequence of set-points: one run per set-point, continued and joined.

Regulation to one set-point cannot identify θ_J: at rest the composite kinematic term sees
m equations :math:`Y_h(q^*)\Delta\theta_J = 0` for l unknowns (DESIGN.md section 4). Moving
through a few set-points stacks the rows :math:`Y_h(q^*_1), Y_h(q^*_2), \dots`; once their
rank is l, :math:`\hat\theta_J \to \theta_J`.

:func:`run_setpoints` regulates to each target :math:`X_{d,j}` for its duration, starting
each run where the previous one ended: the plant state at its last sample and the
controller state (``metadata["final_controller_state"]``), including θ̂_J, the other
estimates and the integral z; only the target changes (:meth:`SPIDController.retargeted`).
A measurement noise or a camera starts afresh with each run (same seed), and a camera's first
held frame is the position at the switch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import Controller
from rled_control.errors import InvalidParameterError
from rled_control.plant import RLEDPlant
from rled_control.result import SERIES, SimulationResult
from rled_control.simulation import run_closed_loop

__all__ = ["SetPoint", "SetPointRun", "run_setpoints"]


class SetPoint(NamedTuple):
    """One target of a sequence.

    Attributes:
        target: X_d (m,). [m]
        duration: how long the controller regulates to it (> 0). [s]
    """

    target: np.ndarray
    duration: float


class RetargetableController(Protocol):
    """A controller that can be rebuilt for another target (e.g. ``SPIDController``)."""

    def retargeted(self, target: ArrayLike) -> Controller:
        """The same controller for another target."""


@dataclass(frozen=True, eq=False)
class SetPointRun:
    """The runs of a set-point sequence and their concatenation.

    Attributes:
        segments: one result per set-point, each on its own time axis from 0.
        start_times: when each set-point starts on the joined time axis (k,). [s]
        targets: the set-points X_d (k, m). [m]
        result: the joined run: time continuous, the first sample of each later segment (the
            same instant as the previous segment's last) dropped, e = X − X_d with each
            sample's own target, X_d = the last target; ``metadata["setpoints"]`` lists the
            targets and start times, the other metadata are the last segment's.
    """

    segments: tuple[SimulationResult, ...]
    start_times: np.ndarray
    targets: np.ndarray
    result: SimulationResult

    def target_at(self, t: ArrayLike) -> np.ndarray:
        """The set-point in force at the joined times ``t``, (N, m) [m] (the old at a switch)."""
        index = np.searchsorted(self.start_times, np.asarray(t, dtype=float), side="left") - 1
        return np.asarray(self.targets[np.maximum(index, 0)])


def _setpoints(setpoints: Sequence[Any], m: int) -> list[SetPoint]:
    if isinstance(setpoints, str | bytes) or len(setpoints) == 0:
        raise InvalidParameterError(
            "setpoints", setpoints, "give a non-empty sequence of (target, duration) pairs"
        )
    checked = []
    for index, item in enumerate(setpoints):
        try:
            target, duration = item
            target = np.array(target, dtype=float)
            duration = float(duration)
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError(
                f"setpoints[{index}]", item, "must be a (target, duration) pair"
            ) from exc
        if target.shape != (m,) or not np.all(np.isfinite(target)):
            raise InvalidParameterError(
                f"setpoints[{index}].target", item[0], f"must be {m} finite values [m]"
            )
        if not (np.isfinite(duration) and duration > 0.0):
            raise InvalidParameterError(
                f"setpoints[{index}].duration", item[1], "must be positive and finite [s]"
            )
        target.setflags(write=False)
        checked.append(SetPoint(target, duration))
    return checked


def run_setpoints(
    plant: RLEDPlant,
    controller: RetargetableController,
    q0: ArrayLike,
    setpoints: Sequence[tuple[ArrayLike, float]],
    **settings: Any,
) -> SetPointRun:
    """Regulate to each set-point in turn, each run continuing the previous one.

    Args:
        plant: the true RLED plant.
        controller: the controller of the first run (its target is replaced by each
            set-point's; its initial state starts the first run).
        q0: initial joint positions (n,) of the first run (from rest, A9).
        setpoints: ``(target, duration)`` pairs: X_d (m,) [m] and how long [s].
        **settings: passed to :func:`~rled_control.simulation.run_closed_loop` for every run
            (``mode``, ``sample_rate``, ``output_rate``, ``camera``, ...); not ``qd0``,
            ``I0`` or ``controller_state0``, which the sequence sets.

    Returns:
        The :class:`SetPointRun`.

    Raises:
        InvalidParameterError: an empty sequence, a target of the wrong shape, a duration
            that is not positive, a setting the sequence sets itself, or a controller
            without ``retargeted``.
        SimulationDivergedError: a run diverged (its ``result`` is that segment's record).
    """
    reserved = {"qd0", "I0", "controller_state0"} & set(settings)
    if reserved:
        raise InvalidParameterError(
            "settings", sorted(reserved), "are set by the sequence (each run continues the last)"
        )
    if not hasattr(controller, "retargeted"):
        raise InvalidParameterError(
            "controller",
            type(controller).__name__,
            "must have retargeted(target) (e.g. SPIDController)",
        )
    sequence = _setpoints(setpoints, plant.m)
    segments: list[SimulationResult] = []
    q, qd, current, state = np.asarray(q0, dtype=float), None, None, None
    for setpoint in sequence:
        result = run_closed_loop(
            plant,
            controller.retargeted(setpoint.target),
            q,
            setpoint.duration,
            qd0=qd,
            I0=current,
            controller_state0=state,
            **settings,
        )
        segments.append(result)
        q, qd, current = result.q[-1], result.qd[-1], result.I[-1]
        state = np.asarray(result.metadata["final_controller_state"], dtype=float)
    durations = np.array([s.duration for s in sequence])
    start_times = np.concatenate(([0.0], np.cumsum(durations)[:-1]))
    targets = np.array([s.target for s in sequence])
    return SetPointRun(tuple(segments), start_times, targets, _join(segments, start_times, targets))


def _join(
    segments: Sequence[SimulationResult], start_times: np.ndarray, targets: np.ndarray
) -> SimulationResult:
    parts: dict[str, list[np.ndarray]] = {name: [] for name in SERIES}
    for index, (segment, start) in enumerate(zip(segments, start_times, strict=True)):
        keep = slice(1 if index else 0, None)  # a later segment's first sample repeats the last
        for name in SERIES:
            values = getattr(segment, name)[keep]
            parts[name].append(values + start if name == "t" else values)
    last = segments[-1]
    metadata = dict(last.metadata)
    metadata["setpoints"] = {
        "targets": targets.tolist(),
        "start_times": start_times.tolist(),
        "horizon": float(start_times[-1] + (last.t[-1] if last.t.size else 0.0)),
    }
    metadata["horizon"] = metadata["setpoints"]["horizon"]
    return SimulationResult(
        **{name: np.concatenate(values) for name, values in parts.items()},
        X_d=targets[-1],
        parameter_names=last.parameter_names,
        joint_names=last.joint_names,
        task_axes=last.task_axes,
        metadata=metadata,
        truncated=any(segment.truncated for segment in segments),
    )
