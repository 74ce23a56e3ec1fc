"""Sweep specs: YAML and Python give the same spec; bad specs fail before anything runs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from rled_control.errors import ConfigError
from rled_control.scenario import load_scenario
from rled_control.sweep import (
    ArmBase,
    ConfigBase,
    Distribution,
    RandomSampling,
    ScenarioBase,
    SweepSpec,
    SweepSpecError,
    load_sweep_spec,
    plan_sweep,
)

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
CASE1 = CONFIGS / "paper_case1.yaml"


def _error(data: dict[str, Any]) -> SweepSpecError:
    with pytest.raises(SweepSpecError) as caught:
        SweepSpec.from_dict(data)
    return caught.value


def _plan_error(spec: SweepSpec) -> SweepSpecError:
    with pytest.raises(SweepSpecError) as caught:
        plan_sweep(spec)
    return caught.value


def test_yaml_and_python_give_the_same_spec(tmp_path: Path) -> None:
    """A spec file (relative paths from its folder) equals the spec built from classes."""
    text = """
name: study
bases:
  - config: ../configs/paper_case1.yaml
  - {robot: ur5, tip: tool0, target: [0.4, 0.2, 0.5], name: ur5}
seeds: 3
kinematic_error: [0.0, 0.2]
mode: [sampled]
grid: {controller.gains.k_p: [100.0, 200.0]}
random:
  count: 2
  axes: {controller.gains.alpha: {uniform: [2.0, 8.0]}}
overrides: {horizon: 0.5}
"""
    folder = CONFIGS.parent / "tests"
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    from_file = SweepSpec.from_dict(yaml.safe_load(text), base_dir=folder)
    built = SweepSpec(
        name="study",
        bases=(
            ConfigBase(config=CASE1),
            ArmBase(robot="ur5", tip="tool0", target=(0.4, 0.2, 0.5), name="ur5"),
        ),
        seeds=3,
        kinematic_error=(0.0, 0.2),
        mode=("sampled",),
        grid={"controller.gains.k_p": (100.0, 200.0)},
        random=RandomSampling(
            count=2, axes={"controller.gains.alpha": Distribution(uniform=(2.0, 8.0))}
        ),
        overrides={"horizon": 0.5},
    )
    assert from_file == built
    assert load_sweep_spec(path).bases[1] == built.bases[1]
    assert SweepSpec.from_dict(yaml.safe_load(built.to_yaml())) == built


def test_defaults_name_the_sweep_and_its_folder() -> None:
    """Without a name, the sweep is named after its bases; the folder is out/sweeps/<name>."""
    spec = SweepSpec(bases=[{"config": CASE1}, {"robot": "ur5", "tip": "tool0"}], targets=2)
    assert spec.sweep_name == "paper_case1+ur5_tool0"
    assert spec.out_dir == Path("out") / "sweeps" / "paper_case1+ur5_tool0"
    assert SweepSpec(bases=[{"config": CASE1}], seeds=4).seed_levels == (1, 2, 3, 4)


def test_a_scenario_object_is_a_base() -> None:
    """In Python, a Scenario is a base; its data is what the spec holds."""
    scenario = load_scenario(CASE1)
    spec = SweepSpec(bases=[ScenarioBase(scenario=scenario)])
    assert spec.bases[0].scenario == scenario.model_dump(mode="json")
    assert spec.bases[0].label == "paper_case1"


@pytest.mark.parametrize(
    ("data", "path", "words"),
    [
        ({"bases": [{"config": "a.yaml"}], "seed": 3}, "seed", "valid keys"),
        ({"bases": [{"config": "a.yaml", "tip": "x"}]}, "bases[0].tip", "unknown key 'tip'"),
        ({"bases": [{"tip": "x"}]}, "bases[0]", "a base is"),
        ({"bases": [{"robot": "ur5", "urdf": "a", "tip": "x"}]}, "bases[0]", "exactly one"),
        ({"bases": []}, "bases", "at least one base"),
        ({"bases": [{"config": "a.yaml"}] * 2}, "bases", "distinct 'name'"),
        ({"bases": [{"config": "a.yaml"}], "kinematic_error": [1.5]}, "kinematic_error[0]", "1"),
        (
            {"bases": [{"config": "a.yaml"}], "actuator_error": [0.1, 0.1]},
            "actuator_error",
            "twice",
        ),
        ({"bases": [{"config": "a.yaml"}], "seeds": 0}, "seeds", ">= 1"),
        ({"bases": [{"config": "a.yaml"}], "mode": ["fast"]}, "mode[0]", "continuous"),
        ({"bases": [{"config": "a.yaml"}], "grid": {"gains.k_p": 3}}, "grid", "list of values"),
        ({"bases": [{"config": "a.yaml"}], "grid": {"gains..k_p": [1]}}, "grid", "field name"),
        (
            {
                "bases": [{"config": "a.yaml"}],
                "random": {"count": 2, "axes": {"g.a": {"uniform": [2, 1]}}},
            },
            "random.axes['g.a']",
            "below high",
        ),
        (
            {"bases": [{"config": "a.yaml"}], "random": {"count": 1, "axes": {"g.a": {}}}},
            "random.axes['g.a']",
            "exactly one",
        ),
        (
            {
                "bases": [{"config": "a.yaml"}],
                "overrides": {"gains": {}},
                "grid": {"gains.k_p": [1]},
            },
            "(top level)",
            "set the same field",
        ),
    ],
)
def test_bad_specs_name_the_offending_key(data: dict, path: str, words: str) -> None:
    """Structural mistakes raise SweepSpecError (a ConfigError) whose path names the key."""
    error = _error(data)
    assert isinstance(error, ConfigError)
    assert error.path == path, str(error)
    assert words in str(error)


@pytest.mark.parametrize("written", ["controller.gains.kp", "gains.kp"])
def test_a_misspelt_axis_path_is_named_before_anything_runs(written: str) -> None:
    """A grid path that is no scenario field fails planning, naming it and the valid keys.

    The spec key is named as written (old form or new); the scenario path in the new form.
    """
    error = _plan_error(SweepSpec(bases=[{"config": CASE1}], grid={written: [100.0]}))
    assert error.path == f"grid[{written!r}]"
    assert "controller.gains.kp: unknown key 'kp'" in str(error) and "'k_p'" in str(error)


def test_old_and_new_path_forms_are_one_field() -> None:
    """``gains.k_p`` and ``controller.gains.k_p`` give the same runs (ids) and scenarios.

    The column keeps the name the spec wrote; two spellings of one field in one spec clash.
    """
    from rled_control.sweep.recipe import scenario_for_run

    plans = [
        plan_sweep(SweepSpec(bases=[{"config": CASE1}], grid={path: [150.0, 250.0]}))
        for path in ("gains.k_p", "controller.gains.k_p")
    ]
    old, new = plans
    assert [run.run_id for run in old.runs] == [run.run_id for run in new.runs]
    assert old.input_columns == ("base", "gains.k_p")
    assert new.input_columns == ("base", "controller.gains.k_p")
    for a, b in zip(old.runs, new.runs, strict=True):
        scenario = scenario_for_run(a.recipe, a.inputs, a.overrides)
        assert scenario == scenario_for_run(b.recipe, b.inputs, b.overrides)
    assert [
        scenario_for_run(r.recipe, r.inputs, r.overrides).controller.gains.k_p for r in old.runs
    ] == [150.0, 250.0]
    clash = _error(
        {
            "bases": [{"config": "a.yaml"}],
            "overrides": {"gains.k_p": 1.0},
            "grid": {"controller.gains.k_p": [2.0]},
        }
    )
    assert "set the same field" in str(clash)


def test_a_controller_key_outside_controller_names_the_path_to_write() -> None:
    """``limit_avoidance.width`` (never a top-level key) is refused with its new path."""
    error = _error({"bases": [{"config": "a.yaml"}], "grid": {"adapt": [True, False]}})
    assert error.path == "grid" and "write 'controller.adapt'" in str(error)


def test_the_controller_type_is_validated_by_the_registry() -> None:
    """An unregistered ``controller.type`` fails planning, listing the registered types."""
    error = _plan_error(SweepSpec(bases=[{"config": CASE1}], grid={"controller.type": ["pid"]}))
    assert error.path == "grid['controller.type']"
    assert "unknown controller type 'pid'" in str(error) and "'spid'" in str(error)


def test_a_bad_axis_value_is_named_with_its_base() -> None:
    """A value the field refuses (a negative gain) fails planning, with the value and base."""
    error = _plan_error(
        SweepSpec(
            bases=[{"config": CASE1}], overrides={"horizon": 1.0}, grid={"gains.k_p": [1, -5]}
        )
    )
    assert error.path == "grid['gains.k_p']"
    assert "gains.k_p = -5 on base 'paper_case1'" in str(error) and "must be > 0" in str(error)


def test_random_axes_are_checked_at_their_extremes() -> None:
    """A random range whose end the field refuses fails planning."""
    spec = SweepSpec(
        bases=[{"config": CASE1}],
        random={"count": 3, "axes": {"gains.alpha": {"uniform": [-1.0, 5.0]}}},
    )
    assert _plan_error(spec).path == "random.axes['gains.alpha']"


def test_a_path_on_a_field_a_named_axis_sets_is_refused() -> None:
    """A grid over the initial θ̂_J clashes with the kinematic_error axis that redraws it."""
    spec = SweepSpec(
        bases=[{"config": CASE1}],
        kinematic_error=[0.1],
        grid={"estimates.theta_J['joint2.x']": [0.4, 0.5]},
    )
    error = _plan_error(spec)
    assert "set by the kinematic_error axis" in str(error)


def test_seeds_that_vary_nothing_are_refused() -> None:
    """Seeds without an error level above 0 (and no noise) would repeat one run."""
    error = _plan_error(SweepSpec(bases=[{"config": CASE1}], seeds=5, kinematic_error=[0.0]))
    assert error.path == "seeds" and "vary nothing" in str(error)


def test_a_missing_config_and_an_unknown_tip_name_their_base(tmp_path: Path) -> None:
    """Base loading errors carry the base's path in the spec."""
    missing = _plan_error(SweepSpec(bases=[{"config": tmp_path / "none.yaml"}]))
    assert missing.path == "bases[0].config" and "not found" in str(missing)
    tip = _plan_error(SweepSpec(bases=[{"robot": "ur5", "tip": "hand", "target": [0.4, 0, 0.4]}]))
    assert tip.path == "bases[0].tip" and "tool0" in str(tip)


def test_targets_of_the_wrong_length_and_a_missing_target() -> None:
    """Listed targets must have one value per task axis; an arm needs a target or targets."""
    error = _plan_error(SweepSpec(bases=[{"config": CASE1}], targets=[[0.5, 0.55, 0.1]]))
    assert error.path == "targets[0]" and "task axes 'xy'" in str(error)
    error = _plan_error(SweepSpec(bases=[{"robot": "ur5", "tip": "tool0"}]))
    assert error.path == "bases[0].target"


def test_missing_spec_file_and_bad_yaml(tmp_path: Path) -> None:
    """A missing or malformed spec file is a SweepSpecError naming the file."""
    with pytest.raises(SweepSpecError, match="not found"):
        load_sweep_spec(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("bases: [config: a\n")
    with pytest.raises(SweepSpecError, match="malformed YAML") as caught:
        load_sweep_spec(bad)
    assert caught.value.source == str(bad)
