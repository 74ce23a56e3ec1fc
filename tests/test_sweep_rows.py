"""One run, one row: the row repeats the run's summary; failures are rows with their reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from rled_control.commands.run import run_summary
from rled_control.scenario import load_scenario, register, simulate
from rled_control.sweep import SweepSpec, SweepSpecError, plan_sweep
from rled_control.sweep.plan import PlannedRun
from rled_control.sweep.recipe import scenario_for_run
from rled_control.sweep.rows import (
    DIVERGED,
    ERROR,
    OK,
    OUTCOME_COLUMNS,
    STALLED,
    TIMING_COLUMNS,
    execute_run,
    outcome,
)
from tests.test_scenario_registry import _toy_type, isolated_registry  # noqa: F401 (fixture)

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"


def _runs(**spec: object) -> tuple[PlannedRun, ...]:
    return plan_sweep(SweepSpec(bases=[{"config": CASE1}], **spec)).runs  # type: ignore[arg-type]


def test_a_row_repeats_the_summary_of_the_same_run() -> None:
    """The outcome columns equal run_summary of simulating the run's scenario directly.

    The run is cut at 0.5 s, before it settles: ``ok`` but not reached, and the row says why
    (the diagnosis of the same summary).
    """
    (run,) = _runs(kinematic_error=[0.2], seeds=[3], overrides={"horizon": 0.5})
    row = execute_run(run)
    summary = run_summary(simulate(scenario_for_run(run.recipe, run.inputs, run.overrides)))
    assert row["status"] == OK and row["run_id"] == run.run_id
    assert {k: row[k] for k, _ in run.columns} == dict(run.columns)
    for column in OUTCOME_COLUMNS:
        if column.name not in TIMING_COLUMNS:
            assert row[column.name] == column.convert(summary.get(column.key)), column.name
    assert row["reached"] is summary["reached"] is False
    assert row["reason"] == summary["reason"] == "still_converging"
    assert row["reason_detail"] == summary["reason_detail"]
    assert row["observed_rate"] > 0.0 and row["remaining_time"] > 0.0
    assert row["controller_type"] == "spid"
    assert row["self_collision"] is None  # the paper's URDF has no collision geometry
    assert row["task_time"] >= row["wall_time"] > 0.0


def test_a_diverging_run_is_a_row_with_its_partial_record() -> None:
    """A sampled loop at 20 Hz diverges: status diverged, the reason, the partial figures."""
    (run,) = _runs(
        overrides={"horizon": 1.0, "simulation.mode": "sampled", "simulation.sample_rate": 20.0}
    )
    row = execute_run(run)
    assert row["status"] == DIVERGED and row["reached"] is False
    assert row["reason"] == "diverged" and "max_state" in row["reason_detail"]
    assert row["simulated_time"] < row["horizon"] == 1.0
    assert row["final_error_norm"] is not None


@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"simulation.max_evaluations_per_second": 100.0}, "right-hand-side evaluations"),
        ({"simulation.max_wall_time": 1e-6, "simulation.mode": "sampled"}, "max_wall_time"),
    ],
)
def test_a_stalled_run_is_a_row_with_its_partial_record(
    overrides: dict[str, object], words: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run past its evaluation or wall-time budget is ``stalled``, with its partial record.

    The budgets are the scenario's own: ``simulation.max_evaluations_per_second`` at 100/s
    (paper case 1 needs about 500/s; the free evaluations lowered to 200, as in
    tests/test_diagnosis.py) and ``simulation.max_wall_time``; the row's reason is the
    record's diagnosis.
    """
    monkeypatch.setattr("rled_control.simulation.continuous.STALL_BASE_EVALUATIONS", 200)
    (run,) = _runs(overrides={"horizon": 10.0, **overrides})
    row = execute_run(run)
    assert row["status"] == STALLED and row["reached"] is False
    assert row["reason"] == "stalled" and words in row["reason_detail"]
    assert row["simulated_time"] < row["horizon"] == 10.0
    assert row["final_error_norm"] is not None


def test_an_unreachable_target_is_an_error_row() -> None:
    """A target out of reach (a ConfigError when resolving) is a row with the error's text."""
    reachable, unreachable = _runs(targets=[[0.5, 0.55], [3.0, 0.0]], overrides={"horizon": 0.1})
    assert execute_run(reachable)["status"] == OK
    row = execute_run(unreachable)
    assert row["status"] == ERROR and row["reached"] is False
    assert row["reason"] == "ConfigError"
    assert row["reason_detail"].startswith("target: X_d = [3.0, 0.0] m is out of reach")
    assert all(row[column.name] is None for column in OUTCOME_COLUMNS)


def test_an_unexpected_exception_is_a_row_not_a_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bug in one run (here a simulator that raises TypeError) costs that run only."""

    def broken(*args: object, **kwargs: object) -> None:
        raise TypeError("boom")

    monkeypatch.setattr("rled_control.scenario.simulate", broken)
    (run,) = _runs(overrides={"horizon": 0.1})
    row = execute_run(run)
    assert row["status"] == ERROR and row["reason"] == "TypeError"
    assert row["reason_detail"] == "unexpected TypeError: boom"


def test_keyboard_interrupt_passes_through(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C during a run is not turned into a row: the sweep stops."""

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("rled_control.scenario.simulate", interrupted)
    (run,) = _runs(overrides={"horizon": 0.1})
    with pytest.raises(KeyboardInterrupt):
        execute_run(run)


def test_each_outcome_column_reads_its_summary_key() -> None:
    """A summary key becomes its column(s); a missing key gives None."""
    per_joint = {"joint2": 1.25, "joint1": 1.5}
    summary = {
        "controller": "spid",
        "final_error_norm": 1.5,
        "peak_voltage": 2.5,
        "joint_limit_violations": per_joint,
        "velocity_limit_exceeded": per_joint,
        "rated_current_exceeded": {},
        "stop_contact": ["joint2", "joint1"],
        "self_collision": {"time": 0.25, "pair": ["forearm", "base"]},
    }
    cells = outcome(summary)
    assert cells["controller_type"] == "spid"
    assert cells["final_error_norm"] == 1.5 and cells["peak_voltage"] == 2.5
    assert cells["joint_limit_violation"] == 1.5 and cells["joint_limit_joints"] == "joint1,joint2"
    assert (
        cells["velocity_limit_ratio"] == 1.5 and cells["velocity_limit_joints"] == "joint1,joint2"
    )
    assert cells["rated_current_ratio"] == 0.0 and cells["rated_current_joints"] == ""
    assert cells["stop_contact"] == "joint1,joint2"
    assert cells["self_collision"] is True and cells["self_collision_time"] == 0.25
    assert cells["self_collision_pair"] == "forearm,base"
    assert all(value is None for value in outcome({}).values())
    assert outcome({"self_collision": None})["self_collision"] is False  # checked: none
    assert outcome({"self_collision": "unavailable: no geometry"})["self_collision"] is None
    assert {column.name for column in OUTCOME_COLUMNS} == set(cells)


def test_a_collision_is_in_the_row_as_the_run_command_reports_it() -> None:
    """A UR5 run that folds its wrist into its upper arm has the summary's first collision.

    From a bent elbow (q3 = 2.2 rad, collision-free) to a target close to the shoulder (the
    tip of a configuration with q3 = 2.9 rad, where the links overlap; without the planned
    path, which refuses a goal in collision); the row's columns equal ``run_summary``'s
    ``self_collision``, and are empty when collisions are not checked.
    """
    folded = (0.0, -1.5, 2.2, 0.0, 0.0, 0.0)
    base = {"robot": "ur5", "tip": "tool0", "target": [0.005, 0.167, 0.165], "q0": folded}
    spec = SweepSpec(
        bases=[{**base, "path": False}],
        overrides={"horizon": 1.0},
    )
    (run,) = plan_sweep(spec).runs
    row = execute_run(run)
    summary = run_summary(simulate(scenario_for_run(run.recipe, run.inputs, run.overrides)))
    collision = summary["self_collision"]
    assert isinstance(collision, dict)
    assert row["self_collision"] is True
    assert row["self_collision_time"] == collision["time"]
    assert row["self_collision_pair"] == ",".join(collision["pair"])
    unchecked = plan_sweep(spec.model_copy(update={"collisions": False})).runs[0]
    assert execute_run(unchecked)["self_collision"] is None


@pytest.mark.usefixtures("isolated_registry")
def test_the_controller_is_an_axis() -> None:
    """A grid over the controller section runs each controller type; a column names it.

    The toy type of tests/test_scenario_registry.py (u = −k q̇, no estimates) registered for
    this test beside SP-ID. The error axes redraw SP-ID's estimates: on a toy base they are
    refused before anything runs.
    """
    register(_toy_type())
    data = load_scenario(CASE1).model_dump(mode="json")
    toy = {"type": "toy", "damping_gain": 1.0}
    runs = _runs(grid={"controller": [data["controller"], toy]}, overrides={"horizon": 0.2})
    rows = [execute_run(run) for run in runs]
    assert [row["status"] for row in rows] == [OK, OK]
    assert [row["controller_type"] for row in rows] == ["spid", "toy"]
    assert rows[0]["theta_J_in_bounds"] is True and rows[1]["theta_J_in_bounds"] is None
    toy_base = {"scenario": {**data, "controller": toy}, "name": "toy"}
    with pytest.raises(SweepSpecError, match="controller is 'toy'") as caught:
        plan_sweep(SweepSpec(bases=[toy_base], kinematic_error=[0.1]))
    assert caught.value.path == "kinematic_error"
