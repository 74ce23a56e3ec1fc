"""Self-contact on the MuJoCo engine (issue 21): contact where Pinocchio passes through.

Where Pinocchio's plant passes the arm through itself, MuJoCo's ends in contact, reported in the
summary, without interpenetration (deepest penetration below ``PENETRATION_TOLERANCE``).

The arm is the paper's two-link robot with collision boxes and a pedestal under the shoulder
(tests/robots/liu_poignet_2link_pedestal.urdf). The start X0 = (0.35, -0.55) m is right of the
pedestal, the target (-0.35, -0.55) m left of it: the task-space controller drives the tip
straight across the column.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from rled_control.plant.mujoco_plant import PENETRATION_TOLERANCE  # noqa: E402
from rled_control.results.summary import summarize  # noqa: E402
from rled_control.scenario import Scenario  # noqa: E402
from rled_control.scenario.engine import with_engine  # noqa: E402
from rled_control.scenario.running import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_case1.yaml"
URDF = ROOT / "tests" / "robots" / "liu_poignet_2link_pedestal.urdf"
#: the pedestal's right face (x of the column's side facing the start) [m]
PEDESTAL_FACE = 0.04


def _data(horizon: float = 1.0) -> dict:
    scenario = Scenario.from_yaml_text(CONFIG.read_text(), base_dir=CONFIG.parent)
    data = scenario.model_dump(mode="json")
    data["name"] = "pedestal"
    data["robot"]["urdf"] = str(URDF)
    data["simulation"]["mode"] = "sampled"
    data["initial_state"] = {
        "X0": [0.35, -0.55],
        "ik_branch": {"joint": "joint2", "sign": "negative"},
    }
    data["target"] = [-0.35, -0.55]
    data["actuators"]["voltage_limit"] = 200.0  # [V] the motors push, within a supply
    data["horizon"] = horizon
    return data


def test_pinocchio_passes_through_where_mujoco_ends_in_contact():
    """Pinocchio's tip crosses the pedestal (a self-collision); MuJoCo's stops at its face."""
    data = _data()
    through = simulate(Scenario.from_dict(data), progress=False)
    through_summary = summarize(through, collisions=True)
    collision = through_summary.checks.self_collision
    assert isinstance(collision, dict) and set(collision["pair"]) == {"base_link", "object"}
    assert through.X[-1, 0] < -PEDESTAL_FACE  # the tip is past the column's far face
    assert through_summary.engine is None  # the Pinocchio plant adds nothing

    stopped = simulate(Scenario.from_dict(with_engine(data, "mujoco")), progress=False)
    engine = summarize(stopped).engine
    assert engine is not None
    first = engine["first_contact"]
    # the contact starts when Pinocchio's run first overlaps (its check's 10 ms grid)
    assert first["pairs"] == [["base_link", "object"]]
    assert collision["time"] - 0.01 <= first["time"] <= collision["time"]
    assert engine["final_contact"]["pairs"] == [["base_link", "object"]]  # ends pressed on it
    assert engine["final_contact"]["normal_force"] > 0.0
    assert engine["peak_contact_force"] >= engine["final_contact"]["normal_force"]
    assert 0.0 < engine["max_penetration"] < PENETRATION_TOLERANCE
    assert engine["interpenetration"] is False
    assert engine["penetration_tolerance"] == PENETRATION_TOLERANCE
    assert np.min(stopped.X[:, 0]) > PEDESTAL_FACE  # the tip never reaches the column


def test_cli_summary_reports_the_contact_and_the_engine(tmp_path):
    """``run --engine mujoco``: summary.json's "engine" section and the printed CONTACT row."""
    scenario = tmp_path / "pedestal.yaml"
    scenario.write_text(Scenario.from_dict(_data(0.5)).to_yaml())
    env = dict(os.environ, PYTHONPATH=str(ROOT), RLED_CONTROL_CACHE=str(tmp_path / "cache"))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "rled_control.cli", "run", str(scenario), "--engine"]
    command += ["mujoco", "--out", str(out), "--no-figures", "--no-progress"]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 3, done.stderr  # not reached: the pedestal is in the way
    summary = json.loads((out / "summary.json").read_text())
    engine = summary["engine"]
    assert engine["engine"] == "mujoco" and engine["contact_pairs"] == 2
    assert engine["first_contact"]["pairs"] == [["base_link", "object"]]
    assert engine["interpenetration"] is False
    rows = {line.split("  ", 1)[0]: line for line in done.stdout.splitlines()}
    assert "plant engine" in rows and "mujoco (step 0.0001 s, RK4" in rows["plant engine"]
    assert "base_link and object at t = 0.154" in rows["CONTACT"]
    assert "no interpenetration: tolerance 3 mm" in rows["CONTACT"]
    assert "in contact at the end (base_link and object" in rows["CONTACT"]
