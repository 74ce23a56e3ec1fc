"""SIGINT and SIGTERM to a running ``rled-control run``: the partial record is kept.

A real child process running a long scenario is sent the signal by its PID (and killed by it
if anything goes wrong); it must exit 130 (SIGINT) or 143 (SIGTERM) leaving a loadable
partial ``result.npz`` and a ``summary.json`` marked interrupted.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rled_control.results.result import SimulationResult

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
LONG_HORIZON = 20_000.0  # [s]


def _long_case(folder: Path) -> Path:
    """configs/paper_case1.yaml recorded at 10 Hz, solved by RK45, in ``folder``.

    Its URDF path is made absolute. RK45 (explicit) keeps steps of about a millisecond at rest
    (the current loop's stiffness), where LSODA's grow to seconds: a continuous run at rest
    stays as slow per simulated second as a sampled one.
    """
    text = CASE1.read_text()
    text = text.replace("../robots/urdf/", f"{REPO / 'robots' / 'urdf'}/")
    text = text.replace("output_rate: 1000.0", "output_rate: 10.0")
    text = text.replace("method: LSODA", "method: RK45")
    path = folder / "paper_case1_long.yaml"
    path.write_text(text)
    return path


def _start_run(out: Path, *extra: str) -> subprocess.Popen[str]:
    """``rled-control run`` of the paper's case 1 for 20,000 s at 10 Hz output, as a child.

    20,000 s take about 85 s (continuous, RK45) and 50 s (sampled) of wall time on the
    compiled path, ten times that on the Python path, with a record of 2·10⁵ samples: the
    interrupt, 2 s after the run has written scenario.yaml, always comes while simulating.
    """
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rled_control.cli",
            "run",
            str(_long_case(out.parent)),
            "--horizon",
            str(LONG_HORIZON),
            "--no-figures",
            "--no-progress",
            "--out",
            str(out),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )


def _wait_for_start(child: subprocess.Popen[str], out: Path, timeout: float = 60.0) -> None:
    """Wait until the child has written scenario.yaml: it does so just before simulating."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and child.poll() is None:
        if (out / "scenario.yaml").is_file():
            return
        time.sleep(0.05)
    raise AssertionError(f"the child never started simulating (exit code {child.poll()})")


@pytest.mark.parametrize(
    ("signal_number", "exit_code", "mode"),
    [(signal.SIGINT, 130, "continuous"), (signal.SIGTERM, 143, "sampled")],
)
def test_signal_to_a_running_cli_keeps_the_partial_record(
    signal_number: int, exit_code: int, mode: str, tmp_path: Path
) -> None:
    """SIGINT (exit 130) or SIGTERM (exit 143) leaves a loadable partial record and summary.

    result.npz loads with SimulationResult.load, is truncated and reaches t > 0 but not the
    horizon; summary.json is marked interrupted with the time and the signal; the scenario
    that ran (with --mode) is in scenario.yaml.
    """
    out = tmp_path / "run"
    child = _start_run(out, "--mode", mode)
    try:
        _wait_for_start(child, out)
        time.sleep(2.0)  # let it simulate a little
        os.kill(child.pid, signal_number)
        stdout, stderr = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            os.kill(child.pid, signal.SIGKILL)
            child.wait()
    assert child.returncode == exit_code, stderr
    name = signal.Signals(signal_number).name
    assert f"interrupted by {name}" in stderr
    result = SimulationResult.load(out / "result.npz")
    assert result.truncated
    assert 0.0 < result.t[-1] < LONG_HORIZON
    assert result.record.simulation.mode == mode and result.interrupted
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"]["signal"] == name
    assert summary["interrupted"]["time"] >= result.t[-1]
    assert summary["simulated_time"] == pytest.approx(result.t[-1])
    assert summary["truncated"] is True
    assert summary["reason"] == "interrupted" and summary["reached"] is False
    assert f"mode: {mode}" in (out / "scenario.yaml").read_text()
    assert "INTERRUPTED" in stdout
