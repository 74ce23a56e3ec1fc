"""A researcher's controller from their own file, with no edit to the package (issue 20).

The plug-in is a temporary ``.py`` file: a :class:`~rled_control.CascadeController` with a
state of its own, registered by :func:`rled_control.register_controller` when imported. It is
run through the real command line in subprocesses (``run``, ``compare``, ``check``, ``sweep``
on a real local Dask cluster of two worker processes), and an installed plug-in is found
through its entry point (a fake distribution's ``*.dist-info`` on ``sys.path``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
CLI = [sys.executable, "-m", "rled_control.cli"]

PLUGIN = """
from typing import Literal

import numpy as np

import rled_control as rc


class Gains(rc.ConfigSection):
    K_p: rc.TaskGain
    K_d: rc.JointGain
    K_i: rc.JointGain


class MyLawConfig(rc.CascadeSection):
    type: Literal["my_law"] = "my_law"
    gains: Gains


class MyLaw(rc.CascadeController):
    name = "my_law"

    def initial_law_state(self):
        return np.zeros(self.n)

    def law(self, measurement, z):
        jacobian = self.jacobian(measurement.q)
        pull = self.saturation.s(self.error(measurement))
        g = self.gains
        torque = -jacobian.T @ (g.K_p * pull) - g.K_d * measurement.qd - g.K_i * z
        return torque / self.theta_K, jacobian.T @ pull


def from_spid(spid):
    return {"K_p": 600.0, "K_d": 40.0, "K_i": 1300.0}


rc.register_controller(
    rc.cascade_controller_type(
        MyLawConfig, MyLaw, summary="a test plug-in", gains_from_spid=from_spid
    )
)
"""


def _cli(
    *args: str, env: dict[str, str] | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess[str]:
    environment = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, env=environment, cwd=cwd, timeout=300
    )


@pytest.fixture()
def plugin(tmp_path: Path) -> Path:
    """The plug-in file."""
    path = tmp_path / "my_law.py"
    path.write_text(PLUGIN)
    return path


@pytest.fixture()
def my_law_config(tmp_path: Path) -> Path:
    """Paper case 1 with ``controller: {type: my_law, ...}``, 0.2 s."""
    data = yaml.safe_load(CASE1.read_text())
    data["robot"]["urdf"] = str(REPO / "robots" / "urdf" / "liu_poignet_2link.urdf")
    estimates = data.pop("estimates")
    for key in ("gains", "bounds", "saturation"):
        data.pop(key)
    estimates.pop("K_N_prime_hat")
    data["controller"] = {
        "type": "my_law",
        "gains": {"K_p": 600.0, "K_d": [40.0, 40.0], "K_i": 1300.0},
        "current_loop": {"bandwidth": 125.0},
        "estimates": estimates,
    }
    data["horizon"] = 0.2
    path = tmp_path / "my_law.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_run_and_check_a_plugin_controller_from_its_yaml(
    tmp_path: Path, plugin: Path, my_law_config: Path
) -> None:
    """``controller: {type: my_law}`` runs and is checked with ``--plugin``; without, exit 2.

    The run's summary names the plug-in's type and shows the estimates it declares (θ̂_J,
    θ̂_K, with the true values beside them); ``check`` runs its linearised test. A wrong
    gain length is a config error naming the path.
    """
    without = _cli("run", str(my_law_config), "--no-figures", "--out", str(tmp_path / "no"))
    assert without.returncode == 2 and "unknown controller type 'my_law'" in without.stderr
    out = tmp_path / "run"
    ran = _cli(
        "run", str(my_law_config), "--plugin", str(plugin), "--no-figures", "--no-progress",
        "--out", str(out),
    )  # fmt: skip
    assert ran.returncode in (0, 3), ran.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "my_law"
    assert summary["estimate_units"] == {"theta_J": "m", "theta_K": "N·m/A"}
    assert summary["theta_K_true"] == [10.0, 8.0] and summary["theta_K"] == [15.0, 12.0]
    checked = _cli("check", str(my_law_config), "--plugin", str(plugin), "--samples", "8")
    assert checked.returncode == 0, checked.stderr
    assert "controller my_law" in checked.stdout and "verdict: stable" in checked.stdout
    data = yaml.safe_load(my_law_config.read_text())
    data["controller"]["gains"]["K_d"] = [40.0, 40.0, 40.0]
    my_law_config.write_text(yaml.safe_dump(data))
    wrong = _cli("check", str(my_law_config), "--plugin", str(plugin))
    assert wrong.returncode == 2 and "controller.gains.K_d: expected 2 values" in wrong.stderr


def test_compare_a_plugin_with_spid(tmp_path: Path, plugin: Path) -> None:
    """``compare CONFIG --plugin FILE --controllers spid my_law`` derives it from SP-ID.

    Without the plug-in, ``my_law`` is not a choice (exit 2). With it, the table has both
    rows and the plug-in's scenario holds SP-ID's initial estimates and its own gains.
    """
    args = ["compare", str(CASE1), "--controllers", "spid", "my_law", "--horizon", "0.2"]
    refused = _cli(*args)
    assert refused.returncode == 2 and "invalid choice: 'my_law'" in refused.stderr
    out = tmp_path / "cmp"
    compared = _cli(*args, "--plugin", str(plugin), "--no-figures", "--out", str(out))
    assert compared.returncode == 0, compared.stderr
    table = (out / "comparison.md").read_text()
    assert "| spid |" in table and "| my_law |" in table
    own = yaml.safe_load((out / "my_law" / "scenario.yaml").read_text())["controller"]
    assert own["type"] == "my_law" and own["gains"] == {"K_p": 600.0, "K_d": 40.0, "K_i": 1300.0}
    assert own["estimates"]["theta_J"]["joint2.x"] == 0.5 and own["estimates"]["K_N_hat"] == [
        15.0,
        12.0,
    ]


def test_a_missing_or_broken_plugin_is_a_clear_error(tmp_path: Path) -> None:
    """A plug-in file that does not exist, or raises on import, is exit 2 naming it."""
    missing = _cli("check", str(CASE1), "--plugin", str(tmp_path / "nope.py"))
    assert (
        missing.returncode == 2 and "nope.py" in missing.stderr and "no such file" in missing.stderr
    )
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('half-written law')\n")
    failed = _cli("check", str(CASE1), "--plugin", str(broken))
    assert failed.returncode == 2
    assert "broken.py" in failed.stderr and "RuntimeError: half-written law" in failed.stderr


@pytest.mark.slow
def test_sweep_imports_the_plugin_on_dask_workers(tmp_path: Path, plugin: Path) -> None:
    """``sweep --plugin FILE --controllers spid my_law --workers 2``: rows from both types.

    The runs go to a local cluster of two worker processes (which never imported the
    file), each derived from the SP-ID base after the kinematic error redraw.
    """
    out = tmp_path / "sweep"
    swept = _cli(
        "sweep", str(CASE1), "--plugin", str(plugin), "--controllers", "spid", "my_law",
        "--kinematic-error", "0.1", "--seeds", "2", "--horizon", "0.2", "--workers", "2",
        "--no-collisions", "--no-report", "--no-progress", "--out", str(out),
    )  # fmt: skip
    assert swept.returncode == 0, swept.stderr
    import pandas as pd

    table = pd.read_parquet(out / "runs.parquet")
    assert sorted(table["status"]) == ["ok"] * 4
    assert sorted(table["controller_type"]) == ["my_law", "my_law", "spid", "spid"]
    assert list(table["controller"]) == list(table["controller_type"])
    assert yaml.safe_load((out / "spec.yaml").read_text())["plugins"] == [str(plugin)]


def _fake_distribution(site: Path, module: str, source: str, value: str) -> None:
    """A distribution ``fake-rled-plugin`` on ``site`` with one entry point, ``value``."""
    (site / f"{module}.py").write_text(source)
    info = site / "fake_rled_plugin-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-rled-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[rled_control.controllers]\nmy_law = {value}\n")


def test_an_installed_plugin_registers_through_its_entry_point(tmp_path: Path) -> None:
    """An entry point of group ``rled_control.controllers`` is loaded with the built-ins.

    In a fresh process with the fake distribution on ``sys.path``, ``my_law`` is registered
    after the built-ins without any ``--plugin``, and is a choice of ``compare``.
    """
    site = tmp_path / "site"
    site.mkdir()
    _fake_distribution(site, "my_law_package", PLUGIN, "my_law_package")
    env = {"PYTHONPATH": f"{site}{os.pathsep}{REPO}"}
    code = (
        "from rled_control.config.registry import controller_types;"
        "print([entry.name for entry in controller_types()])"
    )
    listed = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **env}
    )
    assert listed.returncode == 0, listed.stderr
    assert listed.stdout.strip().endswith("'ta_pd', 'my_law']")
    helped = _cli("compare", "--help", env=env)
    assert helped.returncode == 0 and "my_law" in helped.stdout


def test_a_broken_entry_point_is_an_error_naming_it(tmp_path: Path) -> None:
    """An entry point whose module raises is a PluginError naming the entry point (exit 2)."""
    site = tmp_path / "site"
    site.mkdir()
    _fake_distribution(site, "broken_law", "raise ImportError('needs torch')\n", "broken_law")
    env = {"PYTHONPATH": f"{site}{os.pathsep}{REPO}"}
    failed = _cli("check", str(CASE1), env=env)
    assert failed.returncode == 2
    assert "entry point my_law = 'broken_law' of group rled_control.controllers" in failed.stderr
    assert "fake-rled-plugin" in failed.stderr and "needs torch" in failed.stderr
