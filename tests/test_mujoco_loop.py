"""The MuJoCo engine in the loop (issue 21): same run as Pinocchio, refusals by YAML path."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from rled_control.errors import ConfigError  # noqa: E402
from rled_control.scenario import Scenario  # noqa: E402
from rled_control.scenario.engine import with_engine  # noqa: E402
from rled_control.scenario.running import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_case1.yaml"


def _data(horizon: float) -> dict:
    scenario = Scenario.from_yaml_text(CONFIG.read_text(), base_dir=CONFIG.parent)
    data = scenario.model_dump(mode="json")
    data["simulation"]["mode"] = "sampled"
    data["horizon"] = horizon
    return data


@pytest.mark.slow
def test_paper_case1_sampled_error_norm_agrees_within_one_percent():
    """‖e(t)‖ on MuJoCo within 1 % of Pinocchio's at every sample (2 s of the 10 s run)."""
    data = _data(2.0)
    pinocchio = simulate(Scenario.from_dict(data), progress=False)
    mujoco = simulate(Scenario.from_dict(with_engine(data, "mujoco")), progress=False)
    a, b = np.linalg.norm(pinocchio.e, axis=1), np.linalg.norm(mujoco.e, axis=1)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b) / a) < 0.01
    assert mujoco.record.backend is not None and "mujoco" in mujoco.record.backend.reason
    assert mujoco.metadata["engine"]["first_contact"] is None  # no collision geometry


def test_continuous_mode_refused_with_its_path():
    data = with_engine(_data(1.0), "mujoco")
    data["simulation"]["mode"] = "continuous"
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data).resolve()
    assert caught.value.path == "simulation.mode" and "sampled" in caught.value.message


def test_mujoco_settings_refused_on_pinocchio_and_bad_effects_by_path():
    data = _data(1.0)
    data["plant"] = {"engine": "pinocchio", "timestep": 1e-4}
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data)
    assert caught.value.path == "plant.timestep"
    data = with_engine(_data(1.0), "mujoco")
    data["plant"]["effects"] = {"armature": [0.1, 0.2, 0.3]}
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data).resolve()
    assert caught.value.path == "plant.effects.armature"
    data = with_engine(_data(1.0), "mujoco")
    data["plant"]["timestep"] = 0.01  # longer than the 1 ms period
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data).resolve()
    assert caught.value.path == "plant.timestep"


def test_cli_continuous_on_mujoco_exits_2_naming_the_path(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), RLED_CONTROL_CACHE=str(tmp_path / "cache"))
    command = [sys.executable, "-m", "rled_control.cli", "run", str(CONFIG)]
    command += ["--engine", "mujoco", "--mode", "continuous", "--out", str(tmp_path / "o")]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "simulation.mode" in done.stderr and "sampled" in done.stderr
