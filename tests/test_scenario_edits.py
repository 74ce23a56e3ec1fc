"""Validated edits by path, and the sweeps' controllers axis.

``Scenario.with_values`` and ``--set`` on the scenario commands use the sweeps' paths; the
controllers axis derives every controller from the SP-ID base after the error redraw.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rled_control.errors import ConfigError
from rled_control.scenario import load_scenario
from rled_control.scenario.paths import ScenarioPathError
from rled_control.sweep import ConfigBase, SweepSpec, SweepSpecError, plan_sweep
from rled_control.sweep.recipe import scenario_for_run

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"


def test_with_values_sets_fields_by_path_and_validates() -> None:
    """A path sets exactly its field (the original is unchanged); bad ones name the path."""
    scenario = load_scenario(CASE1)
    changed = scenario.with_values(
        {"controller.gains.alpha": 10, "controller.gains.K_v": [900, 800]}
    )
    assert changed.controller.gains.alpha == 10.0 and changed.controller.gains.K_v == (900.0, 800.0)
    assert scenario.controller.gains.alpha == 5.0
    assert (
        changed.with_values({"controller.gains.alpha": 5.0, "controller.gains.K_v": 1000.0})
        == scenario
    )
    with pytest.raises(ConfigError, match="unknown key 'alfa'") as error:
        scenario.with_values({"controller.gains.alfa": 1})
    assert error.value.path == "controller.gains.alfa"
    with pytest.raises(
        ConfigError, match="must be > 0.*set by controller.gains.alpha = -1"
    ) as error:
        scenario.with_values({"controller.gains.alpha": -1})
    assert error.value.path == "controller.gains.alpha"
    with pytest.raises(ScenarioPathError) as bad:
        scenario.with_values({"controller.gains..alpha": 1})
    assert bad.value.path == "controller.gains..alpha"
    with pytest.raises(ScenarioPathError, match="give each field once"):
        scenario.with_values({"controller.gains": {}, "controller.gains.alpha": 1})


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "rled_control.cli", *args], capture_output=True, text=True,
        env=env, timeout=300,
    )  # fmt: skip


def test_set_on_run_changes_the_scenario_and_refuses_bad_paths(tmp_path: Path) -> None:
    """``run --set PATH=VALUE`` runs (and writes) the changed scenario; a bad path is exit 2."""
    out = tmp_path / "run"
    ran = _cli(
        "run", str(CASE1), "--set", "controller.gains.k_p=150", "--set", "horizon=0.1",
        "--no-figures", "--no-progress", "--out", str(out),
    )  # fmt: skip
    assert ran.returncode in (0, 3), ran.stderr
    written = yaml.safe_load((out / "scenario.yaml").read_text())
    assert written["controller"]["gains"]["k_p"] == 150.0 and written["horizon"] == 0.1
    wrong = _cli("check", str(CASE1), "--set", "controller.gains.kp=150")
    assert wrong.returncode == 2
    assert "with --set: controller.gains.kp: unknown key 'kp'" in wrong.stderr
    malformed = _cli("compare", str(CASE1), "--set", "controller..k_p=1")
    assert malformed.returncode == 2 and "controller..k_p" in malformed.stderr


def test_the_controllers_axis_derives_each_controller_after_the_redraw(tmp_path: Path) -> None:
    """Each controller of the axis starts from the estimates the seed drew for SP-ID.

    The baselines' θ̂_J and K̂_N are the redrawn SP-ID ones of the same seed (and differ
    between seeds); the table gets a ``controller`` column; an unknown name is refused at
    ``controllers[i]`` and a path on ``controller.type`` clashes with the axis.
    """
    spec = SweepSpec(
        bases=[ConfigBase(config=CASE1)],
        controllers=("spid", "approximate_jacobian"),
        kinematic_error=(0.2,),
        actuator_error=(0.2,),
        seeds=2,
        out=tmp_path,
    )
    plan = plan_sweep(spec)
    assert "controller" in plan.input_columns and "controller" in plan.axes
    scenarios = {
        (run.inputs.controller, run.inputs.seed): scenario_for_run(
            run.recipe, run.inputs, run.overrides
        )
        for run in plan.runs
    }
    for seed in (1, 2):
        spid = scenarios["spid", seed].controller
        cascade = scenarios["approximate_jacobian", seed].controller
        assert cascade.type == "approximate_jacobian"
        assert cascade.estimates.theta_J == spid.estimates.theta_J
        assert cascade.estimates.K_N_hat == spid.estimates.K_N_hat
    assert (
        scenarios["spid", 1].controller.estimates.theta_J
        != scenarios["spid", 2].controller.estimates.theta_J
    )
    with pytest.raises(SweepSpecError, match="registered types") as error:
        plan_sweep(spec.model_copy(update={"controllers": ("spid", "nope")}))
    assert error.value.path == "controllers[1]"
    with pytest.raises(SweepSpecError, match="set by the controllers axis"):
        plan_sweep(spec.model_copy(update={"grid": {"controller.type": ("spid",)}}))
