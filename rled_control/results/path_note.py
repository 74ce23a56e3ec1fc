"""The planned path of a run, read back from its record: :func:`recorded_path`.

A run's record holds its complete scenario YAML (:class:`~rled_control.results.record.
ScenarioRecord`); when the SP-ID section carries a ``reference_path``
(:mod:`rled_control.controllers.spid.path_section`, written by the any-arm builder or by the
user), :func:`recorded_path` reads it back: the path's kind, the planner's time and T*
(for the summary) and the joint trajectory q_p(τ) (for the playback's ghost). The section is
re-read from the recorded text, so a saved ``result.npz`` shows the path it was run with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rled_control.controllers.parts.reference_path import JointTrajectory
from rled_control.support.safe_yaml import load_yaml

if TYPE_CHECKING:
    from rled_control.results.record import RunRecord

__all__ = ["NO_PATH", "RecordedPath", "recorded_path"]

#: The path kind of a run without a ``reference_path`` section.
NO_PATH = "none"


@dataclass(frozen=True)
class RecordedPath:
    """A run's reference path, as its record's scenario states it.

    Attributes:
        kind: the planner's note ``"straight"`` or ``"planned"``; ``"given"`` for a section
            without the note (a path the user wrote).
        planning_time: the planner's wall time, or ``None`` without the note. [s]
        end_time: T*, the path's last knot time. [s]
        trajectory: q_p(τ), the joint path.
    """

    kind: str
    planning_time: float | None
    end_time: float
    trajectory: JointTrajectory


def _section(text: str) -> dict[str, Any] | None:
    data = load_yaml(text)
    controller = data.get("controller") if isinstance(data, dict) else None
    section = controller.get("reference_path") if isinstance(controller, dict) else None
    return section if isinstance(section, dict) else None


def recorded_path(record: RunRecord) -> RecordedPath | None:
    """The path of the record's scenario (``controller.reference_path``), or ``None``.

    ``None`` also for a record without a scenario (a direct
    :func:`~rled_control.simulation.run.run_closed_loop`).
    """
    if record.scenario is None:
        return None
    section = _section(record.scenario.yaml)
    if section is None:
        return None
    trajectory = JointTrajectory.from_dict(section["knots"])
    planning_time = section.get("planning_time")
    return RecordedPath(
        kind=str(section.get("kind") or "given"),
        planning_time=None if planning_time is None else float(planning_time),
        end_time=float(trajectory.end_time),
        trajectory=trajectory,
    )
