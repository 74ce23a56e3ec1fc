"""A stop signal in every phase of ``rled-control run`` keeps what was computed.

Real child processes (``subprocess.Popen``) and real signals sent to their PID, landed in a
chosen phase by watching what the phase itself shows: the recording's progress bar on
standard error, the temporary ``.result.npz.*.partial`` file that exists only while
``result.npz`` is written. The phases are made long by the record, not by any switch in the
code: many output samples (10 kHz), which the Python path records at tens of µs each and
every path compresses into ``result.npz`` at about as much. (Integration: the child tests
of ``tests/test_cli_signals.py``; the holding itself: ``tests/test_interrupts.py``.)
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from rled_control.results.result import SimulationResult
from rled_control.simulation.continuous import RECORD_BATCH

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"

#: The recording's progress bar with at least one batch done ("recording:  4%|...| 4096/...").
RECORDED = re.compile(r"recording:[^|]*\|[^|]*\| *[1-9][0-9]*/")

pytestmark = pytest.mark.slow


def _config(folder: Path, *, backend: str, output_rate: float, method: str = "LSODA") -> Path:
    """configs/paper_case1.yaml at ``output_rate``, on ``backend``, its URDF path absolute."""
    text = CASE1.read_text()
    text = text.replace("../robots/urdf/", f"{REPO / 'robots' / 'urdf'}/")
    text = text.replace("output_rate: 1000.0", f"output_rate: {output_rate}")
    text = text.replace("method: LSODA", f"method: {method}")
    text = text.replace("  camera: null", f"  camera: null\n  backend: {backend}")
    path = folder / f"case1_{backend}_{output_rate:g}.yaml"
    path.write_text(text)
    return path


class _Child:
    """``rled-control run`` in a child process, its standard error read as it comes."""

    def __init__(self, config: Path, out: Path, horizon: float, *extra: str) -> None:
        self.out = out
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "rled_control.cli",
                "run",
                str(config),
                "--horizon",
                str(horizon),
                "--no-figures",
                "--out",
                str(out),
                *extra,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=REPO,
        )
        self._stderr = bytearray()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stderr is not None
        while chunk := os.read(self.process.stderr.fileno(), 65536):
            self._stderr.extend(chunk)

    @property
    def stderr(self) -> str:
        return self._stderr.decode(errors="replace")

    def wait_for(self, what: str, found: Callable[[], bool], timeout: float = 120.0) -> None:
        """Wait until ``found()``; fail (with the child's stderr) if it ends or times out."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if found():
                return
            if self.process.poll() is not None:
                break
            time.sleep(0.01)
        raise AssertionError(
            f"never saw {what} (exit code {self.process.poll()}); stderr:\n{self.stderr[-3000:]}"
        )

    def partial_file(self) -> bool:
        """Whether the temporary file of result.npz exists (it does only while writing)."""
        return any(self.out.glob(".result.npz.*.partial"))

    def finish(self, timeout: float = 180.0) -> int:
        """Wait for the exit; kill the child by its PID if it does not exit in time."""
        try:
            code = self.process.wait(timeout=timeout)
        finally:
            if self.process.poll() is None:
                os.kill(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._reader.join(timeout=10)
        return code

    def kill(self) -> None:
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGKILL)
            self.process.wait()


def _complete_record(out: Path, horizon: float) -> tuple[SimulationResult, dict[str, object]]:
    """The record written to ``out``: loadable, to the horizon, with its summary."""
    result = SimulationResult.load(out / "result.npz")
    summary = json.loads((out / "summary.json").read_text())
    assert not list(out.glob(".*.partial")), "a temporary file was left"
    return result, summary


def test_sigint_while_the_python_path_records_keeps_the_batches_recorded(tmp_path: Path) -> None:
    """SIGINT while the Python path records its states: exit 130, the batches done kept.

    The signal lands once the recording's progress bar shows a batch done (the integration
    has ended); the record loads, is truncated between 0 and the horizon on a batch boundary
    (whole batches of RECORD_BATCH samples), and is marked interrupted by SIGINT.
    """
    # 400,001 samples at 10 kHz: about 9 s of recording on the Python path, so the recording's
    # bar (shown once the run has taken PROGRESS_DELAY) appears on a fast, idle machine too (at
    # 100,001 samples the whole run ended within the delay there and no bar was ever drawn)
    horizon = 40.0
    child = _Child(
        _config(tmp_path, backend="python", output_rate=10_000.0), tmp_path / "o", horizon
    )
    try:
        child.wait_for("a batch recorded", lambda: RECORDED.search(child.stderr) is not None)
        os.kill(child.process.pid, signal.SIGINT)
        code = child.finish()
    finally:
        child.kill()
    assert code == 130, child.stderr
    result, summary = _complete_record(tmp_path / "o", horizon)
    assert result.truncated and result.interrupted
    assert 0.0 < result.t[-1] < horizon and result.t.size % RECORD_BATCH == 0
    assert summary["interrupted"] == {"time": pytest.approx(result.t[-1]), "signal": "SIGINT"}


def test_sigint_while_the_python_path_writes_keeps_the_complete_record(tmp_path: Path) -> None:
    """SIGINT while result.npz is written (Python path): the record is finished, then exit 130.

    The signal lands while the temporary result file exists; the child says it received it,
    writes result.npz and summary.json whole (the complete run: to the horizon, not
    truncated), and exits 130.
    """
    horizon = 2.0  # 20,001 samples at 10 kHz: about a second of compression
    child = _Child(
        _config(tmp_path, backend="python", output_rate=10_000.0), tmp_path / "o", horizon
    )
    try:
        child.wait_for("result.npz being written", child.partial_file)
        os.kill(child.process.pid, signal.SIGINT)
        code = child.finish()
    finally:
        child.kill()
    assert code == 130, child.stderr
    result, summary = _complete_record(tmp_path / "o", horizon)
    assert "SIGINT received while the record is completed and written" in child.stderr
    assert not result.truncated and result.t[-1] == pytest.approx(horizon)
    assert summary["simulated_time"] == pytest.approx(horizon)
    assert summary["backend"] == "python" and summary["interrupted"] is None


def test_sigterm_while_the_compiled_path_writes_keeps_the_complete_record(tmp_path: Path) -> None:
    """SIGTERM while result.npz is written (compiled path): the record is finished, exit 143."""
    horizon = 2.0  # 20,001 samples at 10 kHz: about a second of compression
    child = _Child(
        _config(tmp_path, backend="compiled", output_rate=10_000.0), tmp_path / "o", horizon
    )
    try:
        child.wait_for("result.npz being written", child.partial_file, timeout=300.0)
        os.kill(child.process.pid, signal.SIGTERM)
        code = child.finish()
    finally:
        child.kill()
    assert code == 143, child.stderr
    result, summary = _complete_record(tmp_path / "o", horizon)
    assert "SIGTERM received while the record is completed and written" in child.stderr
    assert not result.truncated and result.t[-1] == pytest.approx(horizon)
    assert summary["backend"] == "compiled"


def test_a_signal_while_the_partial_record_is_written_keeps_it(tmp_path: Path) -> None:
    """Ctrl-C during the integration, then again while its partial record is written.

    The first SIGINT stops the integration (compiled path); the second lands while the
    partial result.npz is written and waits for it: the partial record is on disk, whole,
    marked interrupted, and the exit status is 130.
    """
    horizon = 5000.0  # RK45 at rest: ms steps; 100 Hz output
    config = _config(tmp_path, backend="compiled", output_rate=100.0, method="RK45")
    child = _Child(config, tmp_path / "o", horizon)
    try:
        child.wait_for("the run starting", lambda: (tmp_path / "o" / "scenario.yaml").is_file())
        time.sleep(3.0)  # simulate a few hundred seconds
        os.kill(child.process.pid, signal.SIGINT)
        child.wait_for("the partial result.npz being written", child.partial_file)
        os.kill(child.process.pid, signal.SIGINT)
        code = child.finish()
    finally:
        child.kill()
    assert code == 130, child.stderr
    assert "writing the partial record" in child.stderr
    result, summary = _complete_record(tmp_path / "o", horizon)
    assert "SIGINT received while the record is completed and written" in child.stderr
    assert result.truncated and result.interrupted and 0.0 < result.t[-1] < horizon
    assert summary["interrupted"]["signal"] == "SIGINT"  # type: ignore[index]
