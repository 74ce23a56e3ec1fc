"""summarize(result): the typed summary, one URDF load at most, none when the arm is given."""

from __future__ import annotations

import json
import warnings

import pytest

from rled_control.results.record import ArmRecord
from rled_control.results.result import SimulationResult
from rled_control.results.summary import RunSummary, summarize
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper


@pytest.fixture(scope="module")
def short_run() -> SimulationResult:
    """A 0.3 s run of the paper's case 1 (SP-ID: it has θ̂_J, so the summary needs the arm)."""
    return run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), 0.3, progress=False
    )


def _count_loads(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count ArmRecord.load calls (each reads and parses the URDF and builds the model)."""
    calls: list[int] = []
    original = ArmRecord.load

    def counting(self: ArmRecord, *args: object, **kwargs: object) -> object:
        calls.append(1)
        return original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(ArmRecord, "load", counting)
    return calls


def test_summary_with_the_arm_at_hand_loads_no_urdf(
    short_run: SimulationResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Given the run's arm, summarize (collisions included) never reloads the recorded URDF."""
    calls = _count_loads(monkeypatch)
    summary = summarize(short_run, collisions=True, arm=paper.plant().arm)
    assert calls == []
    assert summary.to_dict()["final_believed_tip_error"] is not None


def test_summary_without_the_arm_loads_the_urdf_once(
    short_run: SimulationResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without an arm, the believed tip, the verdict and the collision check share one load."""
    calls = _count_loads(monkeypatch)
    with_arm = summarize(short_run, collisions=True, arm=paper.plant().arm).to_dict()
    calls.clear()
    loaded = summarize(short_run, collisions=True).to_dict()
    assert len(calls) == 1
    with_arm.pop("wall_time"), loaded.pop("wall_time")
    assert loaded == with_arm


def test_summary_is_typed_and_its_json_form_round_trips(short_run: SimulationResult) -> None:
    """The typed fields equal their JSON entries, and the JSON form is plain JSON."""
    summary = summarize(short_run)
    assert isinstance(summary, RunSummary)
    data = summary.to_dict()
    assert json.loads(json.dumps(data)) == data
    assert data["reached"] is summary.reached and data["reason"] == summary.reason
    assert data["controller"] == summary.controller == "spid"
    assert data["final_error_norm"] == summary.final_error_norm
    assert "self_collision" not in data  # not asked for


def test_the_deprecated_method_warns_and_equals_summarize(short_run: SimulationResult) -> None:
    """SimulationResult.summary() still works, warns where its replacement is, and agrees."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = short_run.summary()
    assert any(
        issubclass(w.category, DeprecationWarning) and "rled_control.summarize" in str(w.message)
        for w in caught
    )
    new = summarize(short_run).to_dict()
    assert old == new
