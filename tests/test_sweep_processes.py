"""``rled-control sweep`` as a real process: stop signals (--workers 1) and the folder lock.

Each sweep is a child process started with ``subprocess.Popen`` (so SIGINT is not ignored,
as it is for a background child of a non-interactive shell) and signalled, or killed if
anything goes wrong, by its PID. Its runs are the paper's case 1 sampled for 300 s at a 10 Hz
output: about 2.5 s each on the compiled path, so a signal sent 0.7 s after the first row
is logged lands while the second run simulates.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from rled_control.sweep import load_sweep_spec, read_table, run_sweep
from rled_control.sweep.rows import ERROR, INTERRUPTED, OK
from rled_control.sweep.storage import LOCK_FILE, LOG_FILE, SPEC_FILE, FolderLock

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
RUNS = 2


def _log_lines(folder: Path) -> int:
    path = folder / LOG_FILE
    return len(path.read_text().splitlines()) if path.is_file() else 0


def _start_sweep(out: Path, runs: int = RUNS) -> subprocess.Popen[str]:
    """``rled-control sweep --workers 1`` of ``runs`` runs of about 2.5 s each, as a child."""
    command = [sys.executable, "-m", "rled_control.cli", "sweep", str(CASE1)]
    command += ["--kinematic-error", "0.1", "--seeds", str(runs), "--horizon", "300"]
    command += ["--set", "simulation.mode=sampled", "--set", "simulation.output_rate=10"]
    command += ["--workers", "1", "--out", str(out), "--no-progress", "--no-report"]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO
    )


def _wait_for(
    condition: Callable[[], bool], child: subprocess.Popen[str], timeout: float = 120.0
) -> None:
    """Poll ``condition()`` until true; fail if the child ends or the time runs out first."""
    deadline = time.monotonic() + timeout
    while not condition():
        if child.poll() is not None:
            raise AssertionError(f"the sweep ended first (exit {child.returncode})")
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.02)


def _kill(child: subprocess.Popen[str]) -> None:
    if child.poll() is None:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("signal_number", "exit_code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)]
)
def test_a_signal_stops_an_in_process_sweep_and_a_resume_runs_the_interrupted_run(
    signal_number: int, exit_code: int, tmp_path: Path
) -> None:
    """SIGINT / SIGTERM mid-run: exit 130 / 143, finished rows kept, the run not an error row.

    The interrupted run is ``interrupted`` in the table and absent from the log; resuming runs
    it (and only it): every row ``ok``, the finished row unchanged, wall time included.
    """
    out = tmp_path / "sweep"
    child = _start_sweep(out)
    try:
        _wait_for(lambda: _log_lines(out) >= 1, child)
        time.sleep(0.7)  # the second run is simulating
        os.kill(child.pid, signal_number)
        _, stderr = child.communicate(timeout=120)
    finally:
        _kill(child)
    name = signal.Signals(signal_number).name
    assert child.returncode == exit_code, stderr
    assert f"interrupted by {name}" in stderr and "to resume" in stderr
    table = read_table(out)
    assert ERROR not in set(table["status"])
    finished = table[table["status"] != INTERRUPTED]
    assert (finished["status"] == OK).all()
    assert 1 <= len(finished) == _log_lines(out) < RUNS
    resumed = run_sweep(load_sweep_spec(out / SPEC_FILE), workers=1, progress=False, report=False)
    assert (resumed["status"] == OK).all() and _log_lines(out) == RUNS
    kept = resumed.set_index("run_id").loc[finished["run_id"]].reset_index()
    pd.testing.assert_frame_equal(kept, finished.reset_index(drop=True), check_dtype=False)


@pytest.mark.slow
def test_a_second_sweep_on_a_folder_in_use_is_refused(tmp_path: Path) -> None:
    """While one sweep writes to --out, a second on it exits 2 naming the folder and holder.

    The second runs nothing and writes nothing (spec.yaml is untouched, the log only has the
    first's rows, each run once); the first goes on; once it has ended (here by SIGINT), the
    lock is free again.
    """
    out = tmp_path / "sweep"
    first = _start_sweep(out, runs=40)  # far longer than the test: stopped by SIGINT
    try:
        _wait_for(lambda: _log_lines(out) >= 1, first)  # it is running
        spec_written = (out / SPEC_FILE).stat().st_mtime_ns
        second = _start_sweep(out)
        try:
            _, stderr = second.communicate(timeout=120)
        finally:
            _kill(second)
        assert second.returncode == 2, stderr
        assert f"the sweep folder '{out}' is in use by another sweep (pid {first.pid}" in stderr
        assert "give another --out" in stderr
        assert first.poll() is None  # the first goes on
        assert (out / SPEC_FILE).stat().st_mtime_ns == spec_written
        os.kill(first.pid, signal.SIGINT)
        first.communicate(timeout=120)
    finally:
        _kill(first)
    assert first.returncode == 130
    logged = [json.loads(line)["run_id"] for line in (out / LOG_FILE).read_text().splitlines()]
    assert len(logged) == len(set(logged))  # each run logged once
    with FolderLock(out):  # released when its holder ended
        assert (out / LOCK_FILE).read_text().startswith(f"pid {os.getpid()} ")
