"""One run, one row: the row repeats the run's summary; failures are rows with their reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from rled_control.commands.run import run_summary
from rled_control.scenario import simulate
from rled_control.sweep import SweepSpec, plan_sweep
from rled_control.sweep.plan import PlannedRun
from rled_control.sweep.recipe import scenario_for_run
from rled_control.sweep.rows import (
    DIVERGED,
    ERROR,
    OK,
    OUTCOME_COLUMNS,
    TIMING_COLUMNS,
    execute_run,
    outcome,
)

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"


def _runs(**spec: object) -> tuple[PlannedRun, ...]:
    return plan_sweep(SweepSpec(bases=[{"config": CASE1}], **spec)).runs  # type: ignore[arg-type]


def test_a_row_repeats_the_summary_of_the_same_run() -> None:
    """The outcome columns equal run_summary of simulating the run's scenario directly."""
    (run,) = _runs(kinematic_error=[0.2], seeds=[3], overrides={"horizon": 0.5})
    row = execute_run(run)
    summary = run_summary(simulate(scenario_for_run(run.recipe, run.inputs, run.overrides)))
    assert row["status"] == OK and row["reason"] is None
    assert row["run_id"] == run.run_id
    assert {k: row[k] for k, _ in run.columns} == dict(run.columns)
    for column in OUTCOME_COLUMNS:
        if column.name not in TIMING_COLUMNS:
            assert row[column.name] == column.convert(summary.get(column.key)), column.name
    assert row["reached"] == (summary["settling_time"] is not None)
    assert row["task_time"] >= row["wall_time"] > 0.0


def test_a_diverging_run_is_a_row_with_its_partial_record() -> None:
    """A sampled loop at 20 Hz diverges: status diverged, the reason, the partial figures."""
    (run,) = _runs(
        overrides={"horizon": 1.0, "simulation.mode": "sampled", "simulation.sample_rate": 20.0}
    )
    row = execute_run(run)
    assert row["status"] == DIVERGED and row["reached"] is False
    assert row["reason"].startswith("diverged at t = ") and "max_state" in row["reason"]
    assert row["simulated_time"] < row["horizon"] == 1.0
    assert row["final_error_norm"] is not None


def test_an_unreachable_target_is_an_error_row() -> None:
    """A target out of reach (a ConfigError when resolving) is a row with the error's text."""
    reachable, unreachable = _runs(targets=[[0.5, 0.55], [3.0, 0.0]], overrides={"horizon": 0.1})
    assert execute_run(reachable)["status"] == OK
    row = execute_run(unreachable)
    assert row["status"] == ERROR and row["reached"] is False
    assert row["reason"].startswith("ConfigError: target: X_d = [3.0, 0.0] m is out of reach")
    assert all(row[column.name] is None for column in OUTCOME_COLUMNS)


def test_an_unexpected_exception_is_a_row_not_a_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bug in one run (here a simulator that raises TypeError) costs that run only."""

    def broken(*args: object, **kwargs: object) -> None:
        raise TypeError("boom")

    monkeypatch.setattr("rled_control.scenario.simulate", broken)
    (run,) = _runs(overrides={"horizon": 0.1})
    row = execute_run(run)
    assert row["status"] == ERROR and row["reason"] == "unexpected TypeError: boom"


def test_keyboard_interrupt_passes_through(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C during a run is not turned into a row: the sweep stops."""

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("rled_control.scenario.simulate", interrupted)
    (run,) = _runs(overrides={"horizon": 0.1})
    with pytest.raises(KeyboardInterrupt):
        execute_run(run)


def test_each_outcome_column_reads_its_summary_key() -> None:
    """A summary key becomes its column; a missing key gives None; the summary's reached wins."""
    summary = {
        column.key: {"joint2": 0.25, "joint1": 0.5} if "violations" in column.key else 1.5
        for column in OUTCOME_COLUMNS
    }
    cells = outcome(summary)
    assert cells["final_error_norm"] == 1.5 and cells["peak_voltage"] == 1.5
    assert cells["joint_limit_violation"] == 0.5 and cells["joint_limit_joints"] == "joint1,joint2"
    assert cells["reached"] is True  # a settling time exists
    assert outcome({**summary, "reached": False})["reached"] is False
    empty = outcome({})
    assert all(value is None for name, value in empty.items() if name != "reached")
    assert empty["reached"] is False
    assert outcome({"joint_limit_violations": {}})["joint_limit_violation"] == 0.0
