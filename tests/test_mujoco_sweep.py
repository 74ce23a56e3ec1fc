"""The plant engine as a sweep axis (issue 21): ``--engine`` and ``grid: {plant.engine: ...}``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pandas")

from rled_control.scenario import Scenario  # noqa: E402
from rled_control.sweep.recipe import RunInputs, ScenarioRecipe, scenario_data  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_case1.yaml"
URDF = ROOT / "tests" / "robots" / "liu_poignet_2link_pedestal.urdf"


def _recipe() -> ScenarioRecipe:
    return ScenarioRecipe.of(Scenario.from_yaml_text(CONFIG.read_text(), base_dir=CONFIG.parent))


def test_mujoco_path_value_switches_a_continuous_base_to_sampled_unless_the_run_sets_the_mode():
    """``plant.engine: mujoco`` on a continuous base runs sampled (as ``run --engine``)."""
    engine = [("plant.engine", "mujoco")]
    data = scenario_data(_recipe(), RunInputs(), engine)
    assert data["plant"]["engine"] == "mujoco" and data["simulation"]["mode"] == "sampled"
    kept = scenario_data(_recipe(), RunInputs(), [("plant.engine", "pinocchio")])
    assert kept["simulation"]["mode"] == "continuous"  # Pinocchio keeps the base's mode
    given = scenario_data(_recipe(), RunInputs(mode="continuous"), engine)
    assert given["simulation"]["mode"] == "continuous"  # the run's own mode: refused later
    path = scenario_data(_recipe(), RunInputs(), [*engine, ("simulation.mode", "continuous")])
    assert path["simulation"]["mode"] == "continuous"


def test_cli_sweep_over_engines_one_worker(tmp_path):
    """``sweep CONFIG --engine pinocchio mujoco --mode sampled --workers 1``: a row per engine.

    The base is the pedestal arm of tests/test_mujoco_contacts.py: the Pinocchio row passes
    through (a self-collision, no contact columns); the MuJoCo row has the contact columns.
    """
    data = Scenario.from_yaml_text(CONFIG.read_text(), base_dir=CONFIG.parent).model_dump(
        mode="json"
    )
    data["name"] = "pedestal"
    data["robot"]["urdf"] = str(URDF)
    data["initial_state"] = {
        "X0": [0.35, -0.55],
        "ik_branch": {"joint": "joint2", "sign": "negative"},
    }
    data["target"] = [-0.35, -0.55]
    data["actuators"]["voltage_limit"] = 200.0
    config = tmp_path / "pedestal.yaml"
    config.write_text(Scenario.from_dict(data).to_yaml())
    env = dict(os.environ, PYTHONPATH=str(ROOT), RLED_CONTROL_CACHE=str(tmp_path / "cache"))
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "rled_control.cli", "sweep", str(config), "--engine"]
    command += ["pinocchio", "mujoco", "--mode", "sampled", "--horizon", "0.4", "--workers", "1"]
    command += ["--set", "simulation.backend=python"]  # no kernel build in a fresh cache
    command += ["--out", str(out), "--no-progress", "--no-report"]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=180)
    assert done.returncode == 0, done.stderr
    assert "success per plant.engine" in done.stdout
    import pandas as pd

    table = pd.read_parquet(out / "runs.parquet").set_index("plant.engine")
    assert set(table.index) == {"pinocchio", "mujoco"}
    assert (table["status"] == "ok").all()
    assert table.loc["pinocchio", "self_collision_pair"] == "base_link,object"
    assert pd.isna(table.loc["pinocchio", "first_contact_time"])
    assert 0.15 < table.loc["mujoco", "first_contact_time"] < 0.16
    assert table.loc["mujoco", "peak_contact_force"] > 0.0
    assert 0.0 < table.loc["mujoco", "max_penetration"] < 3e-3
