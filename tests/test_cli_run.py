"""``rled-control run``: writes summary.json, the trajectory and the figures; reports failures.

The main run (paper case 1, full horizon) happens once per module; its summary is checked
against the trajectory read back from the ``.npz`` it wrote.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.cli import main
from rled_control.commands.run import NOT_REACHED
from rled_control.errors import SimulationDivergedError
from rled_control.results.figures import FIGURES
from rled_control.results.result import SimulationResult
from rled_control.scenario import load_scenario

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
PAPER_URDF = REPO / "robots" / "urdf" / "liu_poignet_2link.urdf"


def run_cli(*argv: str) -> tuple[int, str, str]:
    """Run ``rled-control ARGV`` in-process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exit_:  # argparse's own usage errors
            code = int(exit_.code or 0)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def case1_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``rled-control run configs/paper_case1.yaml --out DIR --no-progress``, once."""
    out_dir = tmp_path_factory.mktemp("run") / "case1"
    code, stdout, stderr = run_cli("run", str(CASE1), "--out", str(out_dir), "--no-progress")
    return {"code": code, "stdout": stdout, "stderr": stderr, "out": out_dir}


@pytest.mark.slow
def test_run_writes_summary_trajectory_and_figures(case1_run: dict[str, Any]) -> None:
    """Exit 0; summary.json, result.npz and one PNG per figure are written."""
    assert case1_run["code"] == 0, case1_run["stderr"]
    out: Path = case1_run["out"]
    assert (out / "summary.json").is_file() and (out / "result.npz").is_file()
    for name in FIGURES:
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["files"]) >= {"result.npz", *(f"{name}.png" for name in FIGURES)}


@pytest.mark.slow
def test_summary_agrees_with_the_saved_trajectory(case1_run: dict[str, Any]) -> None:
    """Every figure in summary.json is recomputed from the loaded .npz and agrees."""
    out: Path = case1_run["out"]
    summary = json.loads((out / "summary.json").read_text())
    result = SimulationResult.load(out / "result.npz")
    assert summary["scenario"] == "paper_case1"
    assert summary["final_error_norm"] == pytest.approx(np.linalg.norm(result.e[-1]), rel=1e-12)
    np.testing.assert_allclose(summary["final_error"], result.e[-1], rtol=1e-12)
    outside = np.flatnonzero(np.linalg.norm(result.e, axis=1) > 1e-3)
    assert summary["settling_time"] == pytest.approx(result.t[outside[-1] + 1])
    np.testing.assert_allclose(
        summary["final_current_error_vector"], result.I[-1] - result.I_d[-1], rtol=1e-12
    )
    assert summary["peak_current"] == pytest.approx(np.max(np.abs(result.I)))
    assert summary["theta_J"] == dict(
        zip(result.parameter_names, result.theta_J[-1].tolist(), strict=True)
    )
    np.testing.assert_allclose(summary["theta_K"], result.theta_K[-1])
    assert summary["simulated_time"] == pytest.approx(result.t[-1]) == pytest.approx(10.0)
    assert summary["truncated"] is False


@pytest.mark.slow
def test_printed_table_reports_the_summary(case1_run: dict[str, Any]) -> None:
    """The printed table shows the final error and the 1 mm time of summary.json."""
    summary = json.loads((case1_run["out"] / "summary.json").read_text())
    stdout = case1_run["stdout"]
    assert f"{summary['final_error_norm']:.4g} m" in stdout
    assert f"from t = {summary['settling_time']:.4g} s" in stdout
    assert f"= {summary['final_believed_tip_error']:.4g} m at the end" in stdout


def test_default_output_folder_and_horizon_override(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without --out the files go to out/<config stem>/; --horizon shortens the run.

    0.2 s is too short to reach the target: the run warns, naming the reason, and exits with
    the not-reached status 3.
    """
    monkeypatch.chdir(tmp_path)
    code, _, stderr = run_cli("run", str(CASE1), "--horizon", "0.2", "--no-progress")
    assert code == NOT_REACHED, stderr
    assert "WARNING: the target was not reached" in stderr and "still converging" in stderr
    assert "falling at" in stderr
    summary = json.loads((tmp_path / "out" / "paper_case1" / "summary.json").read_text())
    assert summary["simulated_time"] == pytest.approx(0.2)


def test_invalid_config_exits_2_naming_the_path(tmp_path: Path) -> None:
    """A config error is printed as `rled-control run: error: <file>: <path>: ...`, exit 2."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(CASE1.read_text().replace("  K_v: 1000.0", "  K_v: [1000.0, 1000.0, 1.0]"))
    bad.write_text(bad.read_text().replace("../robots/urdf/", f"{REPO}/robots/urdf/"))
    code, _, stderr = run_cli("run", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2
    assert "rled-control run: error:" in stderr and "gains.K_v: expected 2 values" in stderr
    assert not (tmp_path / "o").exists()


def test_divergence_saves_the_partial_record_and_exits_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On SimulationDivergedError: time and state printed, partial files written, exit 1."""
    import rled_control.scenario as scenario_module

    real_simulate = scenario_module.simulate

    def diverging(scenario: Any, *, progress: bool | None = None) -> SimulationResult:
        base = getattr(scenario, "scenario", scenario)  # a ResolvedScenario or a Scenario
        short = real_simulate(base.model_copy(update={"horizon": 0.05}), progress=False)
        partial = SimulationResult(
            **{
                name: getattr(short, name)
                for name in SimulationResult.__dataclass_fields__
                if name != "truncated"
            },
            truncated=True,
        )
        state = np.concatenate([short.q[-1], short.qd[-1], short.I[-1]])
        raise SimulationDivergedError(0.05, state, "test divergence", result=partial)

    monkeypatch.setattr(scenario_module, "simulate", diverging)
    code, stdout, stderr = run_cli("run", str(CASE1), "--out", str(tmp_path), "--no-progress")
    assert code == 1
    assert "diverged at t = 0.05 s: test divergence" in stderr
    assert "q  = [" in stderr and "I  = [" in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["truncated"] is True
    assert SimulationResult.load(tmp_path / "result.npz").truncated
    assert (tmp_path / "position_errors.png").is_file()
    assert "DIVERGED" in stdout


def test_html_option_calls_the_viz_exporter(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--html FILE hands the simulated result and FILE to rled_control.viz.to_html.

    The planned path it passes is the controller's (none for the paper's).
    """
    calls: list[tuple[Any, Path, Any]] = []

    def fake_to_html(result: SimulationResult, path: Path, *, planned_path: Any = None) -> None:
        calls.append((result, path, planned_path))

    monkeypatch.setattr("rled_control.viz.to_html", fake_to_html, raising=False)
    html = tmp_path / "run.html"
    code, stdout, _ = run_cli(
        "run",
        str(CASE1),
        "--out",
        str(tmp_path),
        "--horizon",
        "0.1",
        "--html",
        str(html),
        "--no-progress",
    )
    assert code == NOT_REACHED  # 0.1 s does not reach the target; the HTML is still written
    assert len(calls) == 1 and calls[0][1] == html
    assert calls[0][0].t[-1] == pytest.approx(0.1)
    assert calls[0][2] is None


# ---------------------------------------------------------------------- any arm, no config


def test_scenario_written_back_reproduces_the_trajectory(tmp_path: Path) -> None:
    """The scenario.yaml a run writes, run again, gives the same trajectory to the bit."""
    first, second = tmp_path / "first", tmp_path / "second"
    code, _, _ = run_cli(
        "run", "--urdf", str(PAPER_URDF), "--tip", "tip", "--task-axes", "xy",
        "--gravity", "0", "-9.81", "0", "--target", "0.5", "0.55",
        "--kinematic-error", "0.2", "--actuator-error", "0.3", "--seed", "2",
        "--horizon", "2", "--out", str(first), "--no-progress", "--no-figures",
    )  # fmt: skip
    assert code in (0, NOT_REACHED)
    code_again, _, _ = run_cli(
        "run", str(first / "scenario.yaml"), "--out", str(second), "--no-progress", "--no-figures"
    )
    assert code_again == code
    a = SimulationResult.load(first / "result.npz")
    b = SimulationResult.load(second / "result.npz")
    for name in ("t", "q", "qd", "I", "u", "theta_J", "theta_K", "theta_R"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert min(a.record.controller.settings["gains"]["Gamma"]) > 0.0  # the default rules' Γ


def test_no_composite_builds_the_papers_kinematic_law(tmp_path: Path) -> None:
    """--no-composite writes Γ = 0 into the run's scenario (the paper's law (12))."""
    code, _, _ = run_cli(
        "run", "--urdf", str(PAPER_URDF), "--tip", "tip", "--task-axes", "xy",
        "--gravity", "0", "-9.81", "0", "--target", "0.5", "0.55", "--no-composite",
        "--horizon", "0.05", "--out", str(tmp_path), "--no-progress", "--no-figures",
    )  # fmt: skip
    assert code in (0, NOT_REACHED)
    written = load_scenario(tmp_path / "scenario.yaml")
    assert written.controller.gains.Gamma == 0.0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (
            ["--robot", "ur5", "--tip", "tool0", "--target", "2.0", "0.0", "0.5"],
            "target: X_d = [2.0, 0.0, 0.5] m is out of reach",
        ),
        (
            ["--robot", "ur5", "--tip", "tool0", "--target", "0.4", "0.2"],
            "invalid target = [0.4, 0.2]: give 3 values, one per task axis 'xyz'",
        ),
        (
            ["--robot", "double_pendulum", "--tip", "link2", "--target", "0", "0", "0"],
            "3 task axes but the chain to 'link2' has only 2 moving joint(s)",
        ),
        (["--robot", "ur5", "--target", "0.4", "0.2", "0.5"], "also give --tip"),
        (
            [
                "--robot",
                "ur5",
                "--tip",
                "tool0",
                "--target",
                "0.4",
                "0.2",
                "0.5",
                "--kinematic-error",
                "1.5",
            ],
            "a relative error lies in [0, 1)",
        ),
    ],
)
def test_bad_arm_runs_fail_before_simulating(
    tmp_path: Path, arguments: list[str], message: str
) -> None:
    """Unreachable target, wrong target length, too few DOF, missing tip, bad error: exit 2."""
    code, stdout, stderr = run_cli("run", *arguments, "--out", str(tmp_path), "--no-progress")
    assert code == 2
    assert message in stderr
    assert not (tmp_path / "result.npz").exists()


def test_urdf_without_inertias_fails_before_simulating(tmp_path: Path) -> None:
    """A URDF whose moving links carry no <inertial> is refused naming the joints, exit 2."""
    import re

    text = re.sub(r"<inertial>.*?</inertial>", "", PAPER_URDF.read_text(), flags=re.S)
    urdf = tmp_path / "no_inertia.urdf"
    urdf.write_text(text)
    code, _, stderr = run_cli(
        "run", "--urdf", str(urdf), "--tip", "tip", "--task-axes", "xy",
        "--target", "0.5", "0.55", "--out", str(tmp_path / "out"), "--no-progress",
    )  # fmt: skip
    assert code == 2
    assert "no mass to the links moved by joints ['joint1', 'joint2']" in stderr
    assert not (tmp_path / "out" / "result.npz").exists()
