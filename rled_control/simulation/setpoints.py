r"""A regulation through a sequence of set-points: one run per set-point, continued and joined.

Regulation to one set-point cannot identify θ_J: at rest the composite kinematic term sees
m equations :math:`Y_h(q^*)\Delta\theta_J = 0` for l unknowns (DESIGN.md section 5). Moving
through a few set-points stacks the rows :math:`Y_h(q^*_1), Y_h(q^*_2), \dots`; once their
rank is l, :math:`\hat\theta_J \to \theta_J`.

:func:`run_setpoints` regulates to each target :math:`X_{d,j}` for its duration, starting
each run where the previous one ended: the plant state at its last sample and the
controller state (:attr:`SimulationResult.final_controller_state
<rled_control.results.result.SimulationResult.final_controller_state>`), including θ̂_J, the other
estimates and the integral z; only the target changes (:meth:`SPIDController.retargeted`).
A measurement noise or a camera starts afresh with each run (same seed), and a camera's first
held frame is the position at the switch.

What it shows (DESIGN.md section 5, ``benchmarks/bench_composite.py``): with the composite
term the believed tip is pinned onto the true one at every rest, but θ̂_J does *not* converge
to θ_J through the set-points: the law sees only the current posture, and the paper's term
L₁ Y_Jᵀ s moves θ̂_J during every transition, so the earlier rests are forgotten.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import Controller, Retargetable
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.camera import CameraFrames
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.results.record import ScenarioRecord
from rled_control.results.result import SERIES, SimulationResult
from rled_control.simulation.run import run_closed_loop

__all__ = ["SetPoint", "SetPointRun", "run_setpoints"]


class SetPoint(NamedTuple):
    """One target of a sequence.

    Attributes:
        target: X_d (m,). [m]
        duration: how long the controller regulates to it (> 0). [s]
    """

    target: np.ndarray
    duration: float


#: The name this module first gave the declared protocol
#: :class:`~rled_control.controllers.base.Retargetable`.
RetargetableController = Retargetable


@dataclass(frozen=True, eq=False)
class SetPointRun:
    """The runs of a set-point sequence and their concatenation.

    Attributes:
        segments: one result per set-point, each on its own time axis from 0.
        start_times: when each set-point starts on the joined time axis (k,). [s]
        targets: the set-points X_d (k, m). [m]
        result: the joined run: time continuous, the first sample of each later segment (the
            same instant as the previous segment's last) dropped, e = X − X_d with each
            sample's own target; its record is the first segment's with the last target
            (``X_d``) and the whole horizon, its final controller state the last segment's,
            its camera frames all segments' on the joined time axis.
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
    controller: Controller,
    q0: ArrayLike,
    setpoints: Sequence[tuple[ArrayLike, float]],
    settings: SimulationSettings | None = None,
    *,
    progress: bool | None = None,
    metadata: dict[str, Any] | None = None,
    scenario: ScenarioRecord | None = None,
) -> SetPointRun:
    """Regulate to each set-point in turn, each run continuing the previous one.

    Args:
        plant: the true RLED plant.
        controller: the controller of the first run (its target is replaced by each
            set-point's; its initial state starts the first run).
        q0: initial joint positions (n,) of the first run (from rest, A9).
        setpoints: ``(target, duration)`` pairs: X_d (m,) [m] and how long [s].
        settings: how to integrate every run (:class:`SimulationSettings`; its defaults
            when ``None``).
        progress: the progress bar of each run (see :func:`run_closed_loop`).
        metadata: the caller's notes, stored in every segment and the joined result.
        scenario: what the runs' scenario knows, for the records.

    Returns:
        The :class:`SetPointRun`.

    Raises:
        InvalidParameterError: an empty sequence, a target of the wrong shape, a duration
            that is not positive, or a controller without ``retargeted``.
        SimulationDivergedError: a run diverged (its ``result`` is that segment's record).
    """
    if not isinstance(controller, Retargetable):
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
            settings,
            progress=progress,
            metadata=metadata,
            qd0=qd,
            I0=current,
            controller_state0=state,
            scenario=scenario,
        )
        segments.append(result)
        q, qd, current = result.q[-1], result.qd[-1], result.I[-1]
        state = result.final_controller_state
    durations = np.array([s.duration for s in sequence])
    start_times = np.concatenate(([0.0], np.cumsum(durations)[:-1]))
    targets = np.array([s.target for s in sequence])
    return SetPointRun(tuple(segments), start_times, targets, _join(segments, start_times, targets))


def _join(
    segments: Sequence[SimulationResult], start_times: np.ndarray, targets: np.ndarray
) -> SimulationResult:
    """The segments as one result on the joined time axis (see :class:`SetPointRun`)."""
    names = (*SERIES, *segments[0].estimates)
    parts: dict[str, list[np.ndarray]] = {name: [] for name in names}
    frames: list[CameraFrames] = []
    for index, (segment, start) in enumerate(zip(segments, start_times, strict=True)):
        keep = slice(1 if index else 0, None)  # a later segment's first sample repeats the last
        for name in names:
            values = getattr(segment, name)[keep]
            parts[name].append(values + start if name == "t" else values)
        if segment.camera_frames is not None:
            shown = segment.camera_frames
            frames.append(
                CameraFrames(shown.exposure_times + start, shown.arrival_times + start, shown.X)
            )
    first, last = segments[0], segments[-1]
    joined = {name: np.concatenate(values) for name, values in parts.items()}
    record = dataclasses.replace(
        first.record,
        target=tuple(float(x) for x in targets[-1]),
        horizon=float(start_times[-1] + last.record.horizon),
    )
    return SimulationResult(
        **{name: joined[name] for name in SERIES},
        estimates={name: joined[name] for name in first.estimates},
        record=record,
        metadata=dict(last.metadata),
        truncated=any(segment.truncated for segment in segments),
        wall_time=sum(segment.wall_time or 0.0 for segment in segments),
        divergence=last.divergence,
        final_controller_state=last.final_controller_state,
        camera_frames=None
        if not frames
        else CameraFrames(
            np.concatenate([f.exposure_times for f in frames]),
            np.concatenate([f.arrival_times for f in frames]),
            np.concatenate([f.X for f in frames]),
        ),
    )
