"""The key figures of a run, as one typed value: :func:`summarize` → :class:`RunSummary`.

This module is the only one that combines a :class:`~rled_control.results.result.SimulationResult`
with its verdict (:mod:`~rled_control.results.diagnosis`) and its believed kinematics
(:mod:`~rled_control.results.believed`), so the result type itself imports neither (the cycle
``result`` ↔ ``diagnosis`` ↔ ``believed`` of the flat layout is gone).

What needs the arm (the believed tip error, the verdict's σ_min/σ_max of Ĵ, the self-collision
check) uses the ``arm`` the caller passes — the run command passes the one its scenario
resolved, so nothing is reloaded — and otherwise loads the recorded URDF **once** for all of
them. :meth:`RunSummary.to_dict` is the JSON form ``summary.json`` and the sweep rows hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import UrdfNotFoundError
from rled_control.results.believed import KINEMATIC_ESTIMATE, believed_tip_error
from rled_control.results.diagnosis import Diagnosis, RunChecks, check_run, diagnose
from rled_control.results.path_note import NO_PATH, recorded_path

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.results.result import SimulationResult

__all__ = ["DEFAULT_TOLERANCE", "RunSummary", "summarize"]

#: The error band of ``settling_time`` and ``reached`` when none is given [m] (1 mm).
DEFAULT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class RunSummary:
    """The key figures of one run (what ``summary.json`` holds).

    Attributes:
        scenario: the run's name (its record's; None if it has none).
        controller: the controller's registered type.
        tolerance: the error band of ``settling_time`` and ``reached``. [m]
        final_error_norm: ‖e‖ at the end (None for an empty record). [m]
        settling_time: time to reach and stay within ``tolerance`` (None if never). [s]
        peak_current: max |I|. [A]
        peak_voltage: max |u|. [V]
        rms_current_error: RMS over time of ‖I − I_d‖. [A]
        final_current_error: ‖I − I_d‖ at the end. [A]
        final_believed_tip_error: ‖h(q, θ̂_J) − X‖ at the end, for a controller with a
            kinematic estimate (``has_believed_tip`` false otherwise; None when the recorded
            URDF is gone). [m]
        has_believed_tip: whether the controller has a kinematic estimate θ̂_J.
        estimate_checks: ``<name>_in_bounds`` for each estimate the law bounds and
            ``<name>_positive`` for each it needs positive.
        horizon: the requested horizon. [s]
        simulated_time: the time the record reaches. [s]
        wall_time: the run's wall-clock time. [s]
        backend: which code computed the run (``"compiled"``, ``"python"``; None for a record
            written before there was a choice).
        backend_reason: why that backend.
        truncated: whether the record was truncated.
        interrupted_time: the time an interrupted run had reached, else None. [s]
        diagnosis: the verdict (:func:`~rled_control.results.diagnosis.diagnose`).
        checks: the run's checks (:func:`~rled_control.results.diagnosis.check_run`).
        collisions_checked: whether ``checks.self_collision`` was looked for.
        final_error: e at the end, per task axis. [m]
        final_current_error_vector: Ĩ at the end. [A]
        max_error_norm_after_settling: max ‖e‖ after ``settling_time``. [m]
        estimates: each estimate's final value under its name (θ_J as {parameter: value},
            per-joint ones as lists) and ``<name>_true`` where the record knows the truth.
        estimate_units: {estimate name: unit}.
        engine: what a plant engine other than Pinocchio adds (the run's
            ``metadata["engine"]``: MuJoCo's first contact, contact forces, temperatures).
        path_kind: the reference path's kind, from the record's scenario
            (``controller.reference_path``, :func:`~rled_control.results.path_note.
            recorded_path`): ``"straight"``, ``"planned"``, ``"given"`` (a section without the
            planner's note) or ``"none"`` (no path: the paper's constant set-point).
        planning_time: the planner's wall time (None without a path or the note). [s]
        path_end_time: T*, the time the path arrives at X_d (None without a path). [s]
    """

    scenario: str | None
    controller: str
    tolerance: float
    final_error_norm: float | None
    settling_time: float | None
    peak_current: float | None
    peak_voltage: float | None
    rms_current_error: float | None
    final_current_error: float | None
    final_believed_tip_error: float | None
    has_believed_tip: bool
    estimate_checks: Mapping[str, bool | None]
    horizon: float
    simulated_time: float | None
    wall_time: float | None
    backend: str | None
    backend_reason: str | None
    truncated: bool
    interrupted_time: float | None
    diagnosis: Diagnosis
    checks: RunChecks
    collisions_checked: bool
    final_error: list[float] | None = None
    final_current_error_vector: list[float] | None = None
    max_error_norm_after_settling: float | None = None
    estimates: Mapping[str, Any] = field(default_factory=dict)
    estimate_units: Mapping[str, str] = field(default_factory=dict)
    engine: Mapping[str, Any] | None = None
    path_kind: str = NO_PATH
    planning_time: float | None = None
    path_end_time: float | None = None

    @property
    def reached(self) -> bool:
        """Whether ‖e‖ stayed within the tolerance from some time to the end."""
        return self.diagnosis.reached

    @property
    def reason(self) -> str:
        """The verdict's reason (a key of :data:`rled_control.results.diagnosis.REASONS`)."""
        return self.diagnosis.reason

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (the keys and order of ``summary.json``)."""
        data: dict[str, Any] = {
            "scenario": self.scenario,
            "controller": self.controller,
            "final_error_norm": self.final_error_norm,
            "settling_time": self.settling_time,
            "tolerance": self.tolerance,
            "peak_current": self.peak_current,
            "peak_voltage": self.peak_voltage,
            "rms_current_error": self.rms_current_error,
            "final_current_error": self.final_current_error,
        }
        if self.has_believed_tip:
            data["final_believed_tip_error"] = self.final_believed_tip_error
        data.update(self.estimate_checks)
        data.update(
            {
                "horizon": self.horizon,
                "path_kind": self.path_kind,
                "planning_time": self.planning_time,
                "path_end_time": self.path_end_time,
                "simulated_time": self.simulated_time,
                "wall_time": self.wall_time,
                "backend": self.backend,
                "backend_reason": self.backend_reason,
                "truncated": self.truncated,
                "interrupted": (
                    None if self.interrupted_time is None else {"time": self.interrupted_time}
                ),
                "joint_limit_violations": dict(self.checks.limit_excursions),
                "reached": self.diagnosis.reached,
                "reason": self.diagnosis.reason,
                "reason_detail": self.diagnosis.detail,
                "observed_rate": self.diagnosis.rate,
                "remaining_time": self.diagnosis.remaining_time,
            }
        )
        checks = self.checks.to_dict()
        checks.pop("limit_excursions")  # the same as joint_limit_violations
        if not self.collisions_checked:
            checks.pop("self_collision")
        data.update(checks)
        if self.engine is not None:  # what a plant engine other than Pinocchio adds
            data["engine"] = dict(self.engine)
        if self.final_error is None:
            return data
        data.update(
            {
                "final_error": self.final_error,
                "final_current_error_vector": self.final_current_error_vector,
                "max_error_norm_after_settling": self.max_error_norm_after_settling,
            }
        )
        data.update(self.estimates)
        data["estimate_units"] = dict(self.estimate_units)
        return data


class _ArmOnce:
    """The run's arm: the one given, or the recorded URDF loaded at most once."""

    def __init__(self, result: SimulationResult, arm: ArmModel | None) -> None:
        self._result = result
        self._arm = arm

    def get(self) -> ArmModel:
        """The arm (loads the recorded URDF on the first call without one)."""
        if self._arm is None:
            self._arm = self._result.record.arm.load()
        return self._arm

    @property
    def loaded(self) -> ArmModel | None:
        """The arm if given or already loaded, else None (the callee loads it if it must)."""
        return self._arm


def summarize(
    result: SimulationResult,
    tolerance: float = DEFAULT_TOLERANCE,
    *,
    collisions: bool = False,
    arm: ArmModel | None = None,
) -> RunSummary:
    """The key figures of ``result`` (what ``rled-control run`` writes as ``summary.json``).

    Args:
        result: the run.
        tolerance: the error band of ``settling_time`` and ``reached``. [m]
        collisions: also look for the first self-collision (loads the collision meshes; off
            by default, on in ``rled-control run``'s ``summary.json``).
        arm: the run's arm, if at hand (the resolved scenario's); otherwise the recorded
            URDF is loaded once, and only if a figure needs it.

    Returns:
        The run's :class:`RunSummary`.
    """
    arm_once = _ArmOnce(result, arm)
    empty = result.t.size == 0
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged record may be huge
        current_error = np.linalg.norm(result.current_error, axis=1)
        rms_current_error = math.sqrt(float(np.mean(current_error**2))) if not empty else None
    has_believed_tip = KINEMATIC_ESTIMATE in result.estimates
    believed_error: float | None = None
    if has_believed_tip and not empty:
        try:
            epsilon = believed_tip_error(result, arm_once.get(), samples=slice(-1, None))
        except UrdfNotFoundError:
            epsilon = None
        believed_error = None if epsilon is None else float(np.linalg.norm(epsilon[-1]))
    estimate_checks: dict[str, bool | None] = {}
    for info in result.estimate_info:
        if info.bounded:
            estimate_checks[f"{info.name}_in_bounds"] = result.in_bounds(info.name)
        if info.positive:
            estimate_checks[f"{info.name}_positive"] = bool(
                np.all(result.estimates[info.name] > 0.0)
            )
    verdict = diagnose(result, tolerance, arm_once.loaded)
    checks = check_run(result, arm_once.loaded, collisions)
    backend = result.record.backend
    settling = None if empty else result.settling_time(tolerance)
    path = recorded_path(result.record)
    summary = RunSummary(
        scenario=result.record.name,
        controller=result.record.controller.type,
        tolerance=float(tolerance),
        final_error_norm=None if empty else float(result.error_norm[-1]),
        settling_time=settling,
        peak_current=None if empty else float(np.max(np.abs(result.I))),
        peak_voltage=None if empty else float(np.max(np.abs(result.u))),
        rms_current_error=rms_current_error,
        final_current_error=None if empty else float(current_error[-1]),
        final_believed_tip_error=believed_error,
        has_believed_tip=has_believed_tip,
        estimate_checks=estimate_checks,
        horizon=result.record.horizon,
        simulated_time=None if empty else float(result.t[-1]),
        wall_time=result.wall_time,
        backend=None if backend is None else backend.name,
        backend_reason=None if backend is None else backend.reason,
        truncated=result.truncated,
        interrupted_time=(
            result.divergence.time if result.divergence is not None and result.interrupted else None
        ),
        diagnosis=verdict,
        checks=checks,
        collisions_checked=collisions,
        engine=result.metadata.get("engine"),
        path_kind=NO_PATH if path is None else path.kind,
        planning_time=None if path is None else path.planning_time,
        path_end_time=None if path is None else path.end_time,
    )
    if empty:
        return summary
    after = result.error_norm[result.t >= settling] if settling is not None else None
    estimates: dict[str, Any] = {}
    for info in result.estimate_info:
        final = result.estimates[info.name][-1].tolist()
        truth = result.record.true_values(info)
        if info.entries == "kinematic_parameter":
            estimates[info.name] = dict(zip(result.parameter_names, final, strict=True))
            if truth is not None:
                estimates[f"{info.name}_true"] = dict(
                    zip(result.parameter_names, truth.tolist(), strict=True)
                )
        else:
            estimates[info.name] = final
            if truth is not None:
                estimates[f"{info.name}_true"] = truth.tolist()
    return RunSummary(
        **{
            **summary.__dict__,
            "final_error": result.e[-1].tolist(),
            "final_current_error_vector": result.current_error[-1].tolist(),
            "max_error_norm_after_settling": None if after is None else float(np.max(after)),
            "estimates": estimates,
            "estimate_units": {info.name: info.unit for info in result.estimate_info},
        }
    )
