"""The cuts of a run's overhead keep every output: the record's YAML, reach checks, sweep rows."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest
import yaml

import rled_control as rc
from rled_control.errors import ConfigError
from rled_control.results.record import ArmRecord
from rled_control.scenario import resolution
from rled_control.scenario.schema import YAML_DUMPER

REPO = Path(__file__).resolve().parents[1]
CASE1 = REPO / "configs" / "paper_case1.yaml"


def python_emitter_text(scenario: rc.Scenario) -> str:
    """The text the pure-Python safe dumper writes for ``scenario`` (to_yaml before the cut)."""
    data = scenario.model_dump(mode="json")
    if data.get("plant") is None:
        data.pop("plant", None)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)


@pytest.mark.parametrize("config", sorted(glob.glob(str(REPO / "configs" / "*.yaml"))))
def test_to_yaml_text_is_the_python_emitters(config: str) -> None:
    """Every shipped config: libyaml's emitter writes the pure-Python emitter's exact text."""
    scenario = rc.load_scenario(config)
    assert scenario.to_yaml() == python_emitter_text(scenario)
    assert rc.Scenario.from_yaml_text(scenario.to_yaml()) == scenario


def test_any_arm_scenario_yaml_is_unchanged_and_the_record_round_trips(tmp_path: Path) -> None:
    """A default-rule UR5 scenario: same text as before; its saved run's record reads back to it.

    The record's YAML, saved in result.npz and loaded again, is the scenario's text, and that
    text loads to an equal scenario.
    """
    arm = rc.ArmModel.from_example_robot_data("ur5", tip="tool0")
    scenario = rc.scenario_from_arm(
        arm,
        [0.4, 0.2, 0.4],
        q0=np.array([0.0, -1.2, 1.4, -1.6, -1.57, 0.0]),
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=3,
        horizon=0.05,
        example_robot_data="ur5",
    )
    assert YAML_DUMPER is getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    assert scenario.to_yaml() == python_emitter_text(scenario)
    result = rc.simulate(scenario, progress=False)
    loaded = rc.SimulationResult.load(result.save(tmp_path / "run.npz"))
    assert loaded.record.scenario is not None
    assert loaded.record.scenario.yaml == scenario.to_yaml()
    assert rc.Scenario.from_yaml_text(loaded.record.scenario.yaml) == scenario


def test_reach_and_start_are_solved_once_per_arm_content() -> None:
    """A second resolution of the same scenario reuses the target's and X0's inverse kinematics.

    The served start is a copy, and equal to the first; another target is solved again, and a
    target out of reach is refused on every resolution.
    """
    scenario = rc.load_scenario(CASE1)  # (loading resolves it once too)
    resolution.REACH.clear()
    first = scenario.resolve()
    assert resolution.REACH.misses == 2 and resolution.REACH.hits == 0  # target, then X0
    first.q0[:] = 0.0
    again = scenario.resolve()
    assert resolution.REACH.hits == 2
    np.testing.assert_array_equal(again.q0, scenario.resolve().q0)
    assert not np.array_equal(again.q0, first.q0)
    moved = scenario.model_copy(update={"target": (0.45, 0.55)}).resolve()
    assert resolution.REACH.misses == 3 and moved.target[0] == 0.45
    far = scenario.model_copy(update={"target": (5.0, 0.0)})
    for _ in range(2):
        with pytest.raises(ConfigError, match="out of reach"):
            far.resolve()


def test_sweep_row_summarises_with_the_resolved_arm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A sweep's run does not load the recorded URDF again for its summary (the arm is at hand)."""
    from rled_control.sweep import SweepSpec, plan_sweep
    from rled_control.sweep.rows import execute_run

    spec = SweepSpec(
        name="rows",
        bases=[{"config": CASE1}],
        seeds=1,
        kinematic_error=(0.1,),
        overrides={"horizon": 0.05},
        out=tmp_path,
    )
    (run,) = plan_sweep(spec).runs

    def refuse(self: ArmRecord) -> None:
        raise AssertionError("the summary loaded the recorded URDF again")

    monkeypatch.setattr(ArmRecord, "load", refuse)
    row = execute_run(run)
    assert row["status"] == "ok", row
