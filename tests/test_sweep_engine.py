"""The sweep engine on a real Dask local cluster (2 worker processes, closed after the tests).

Covers the table's rows and columns, determinism across worker counts, resume, a worker
killed by its PID mid-sweep, Ctrl-C of the command (a subprocess sent SIGINT), an
unreachable scheduler and workers of another version. The sweeps are small: the paper's
case at a horizon of 0.3-1 s in sampled-data mode.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client

from rled_control.cli import main
from rled_control.sweep import (
    SchedulerUnreachableError,
    SweepSpec,
    WorkerEnvironmentError,
    connect,
    load_sweep_spec,
    local_cluster,
    read_table,
    run_sweep,
)
from rled_control.sweep.rows import INTERRUPTED, OK, TIMING_COLUMNS
from rled_control.sweep.storage import LOG_FILE, RESULT_COLUMNS

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
CASE2 = REPO / "configs" / "paper_case2.yaml"
SAMPLED = {"simulation.mode": "sampled"}


def _spec(out: Path, seeds: int = 3, horizon: float = 0.3) -> SweepSpec:
    return SweepSpec(
        bases=[{"config": CASE1}, {"config": CASE2}],
        kinematic_error=[0.1, 0.3],
        seeds=seeds,
        overrides={"horizon": horizon, **SAMPLED},
        out=out,
    )


def _log_lines(folder: Path) -> int:
    path = folder / LOG_FILE
    return len(path.read_text().splitlines()) if path.is_file() else 0


def _outcomes(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=list(TIMING_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    """A local cluster of 2 worker processes, 1 thread each, shared by this module's tests."""
    with local_cluster(2) as cluster, Client(cluster) as dask_client:
        yield dask_client


def test_the_table_has_a_row_per_run_and_the_documented_columns(
    client: Client, tmp_path: Path
) -> None:
    """One row per planned run, in the plan's order, inputs then results; the files exist."""
    frame = run_sweep(_spec(tmp_path), client, progress=False)
    assert len(frame) == 2 * 2 * 3 and frame["run_id"].is_unique
    assert list(frame.columns) == [
        "run_id",
        "base",
        "kinematic_error",
        "seed",
        *RESULT_COLUMNS,
    ]
    assert (frame["status"] == OK).all()
    assert list(frame["seed"]) == [1, 2, 3] * 4
    assert list(frame["base"]) == ["paper_case1"] * 6 + ["paper_case2"] * 6
    pd.testing.assert_frame_equal(read_table(tmp_path), frame, check_dtype=False)
    assert _log_lines(tmp_path) == len(frame)
    for name in ("spec.yaml", "report.md", "success_rate.png"):
        assert (tmp_path / name).is_file()
    assert load_sweep_spec(tmp_path / "spec.yaml") == _spec(tmp_path)


def test_the_same_spec_gives_the_same_rows_on_one_or_two_workers(
    client: Client, tmp_path: Path
) -> None:
    """In-process (1 worker) and a 2-process cluster give equal rows, timings aside."""
    serial = run_sweep(_spec(tmp_path / "one"), workers=1, progress=False, report=False)
    parallel = run_sweep(_spec(tmp_path / "two"), client, progress=False, report=False)
    pd.testing.assert_frame_equal(_outcomes(serial), _outcomes(parallel))


def test_resume_skips_finished_runs(client: Client, tmp_path: Path) -> None:
    """Re-running runs nothing; a spec with more seeds runs only the new seeds."""
    first = run_sweep(_spec(tmp_path), client, progress=False, report=False)
    again = run_sweep(_spec(tmp_path), client, progress=False, report=False)
    assert _log_lines(tmp_path) == 12
    pd.testing.assert_frame_equal(first, again)
    larger = run_sweep(_spec(tmp_path, seeds=5), client, progress=False, report=False)
    assert _log_lines(tmp_path) == 20 and len(larger) == 20
    kept = larger.set_index("run_id").loc[first["run_id"]].reset_index()
    pd.testing.assert_frame_equal(kept, first)  # wall times too: the runs were not repeated


def test_a_killed_worker_costs_no_run_and_repeats_none(client: Client, tmp_path: Path) -> None:
    """SIGKILL one worker mid-sweep: its task runs elsewhere, each run is a row exactly once.

    The worker's nanny starts a new worker process, so the module's cluster stays usable.
    """
    spec = _spec(tmp_path, seeds=4, horizon=0.6)
    before = client.run(os.getpid)
    victim = sorted(before.values())[0]
    killed_at: list[int] = []

    def kill_when_started() -> None:
        deadline = time.monotonic() + 60.0
        while _log_lines(tmp_path) < 3 and time.monotonic() < deadline:
            time.sleep(0.005)
        killed_at.append(_log_lines(tmp_path))
        os.kill(victim, signal.SIGKILL)

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    frame = run_sweep(spec, client, progress=False, report=False)
    killer.join()
    assert killed_at and killed_at[0] < len(frame)  # the worker died mid-sweep
    assert victim not in client.run(os.getpid).values()
    assert len(frame) == 16 and frame["run_id"].is_unique
    assert (frame["status"] == OK).all()
    assert _log_lines(tmp_path) == 16


def test_ctrl_c_keeps_finished_runs_and_the_next_run_resumes(
    client: Client, tmp_path: Path
) -> None:
    """SIGINT to `rled-control sweep`: exit 130, finished rows kept; resuming runs the rest."""
    command = [sys.executable, "-m", "rled_control.cli", "sweep", str(CASE1)]
    command += ["--kinematic-error", "0.2", "--seeds", "24", "--horizon", "0.6"]
    command += ["--set", "simulation.mode=sampled", "--workers", "2", "--out", str(tmp_path)]
    command += ["--no-progress", "--no-report"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while _log_lines(tmp_path) < 4 and time.monotonic() < deadline:
            if process.poll() is not None:
                break
            time.sleep(0.02)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "to resume" in stderr
    interrupted = read_table(tmp_path)
    finished = interrupted[interrupted["status"] != INTERRUPTED]
    assert 4 <= len(finished) == _log_lines(tmp_path) < 24
    assert (finished["status"] == OK).all()
    resumed = run_sweep(load_sweep_spec(tmp_path / "spec.yaml"), client, progress=False)
    assert (resumed["status"] == OK).all() and _log_lines(tmp_path) == 24
    kept = resumed.set_index("run_id").loc[finished["run_id"]].reset_index()
    pd.testing.assert_frame_equal(kept, finished.reset_index(drop=True), check_dtype=False)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_an_unreachable_scheduler_is_a_clear_error_within_its_timeout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Nobody listening: SchedulerUnreachableError after the timeout; the command exits 2."""
    address = f"tcp://127.0.0.1:{_free_port()}"
    start = time.monotonic()
    with pytest.raises(SchedulerUnreachableError) as caught:
        connect(address, timeout=1.0)
    assert time.monotonic() - start < 15.0
    assert caught.value.address == address and caught.value.timeout == 1.0
    assert isinstance(caught.value, ConnectionError)
    code = main(
        ["sweep", str(CASE1), "--seeds", "2", "--kinematic-error", "0.1", "--out", str(tmp_path)]
        + ["--scheduler", address, "--scheduler-timeout", "1"]
    )
    assert code == 2
    assert f"no Dask scheduler answered at {address} within 1 s" in capsys.readouterr().err


def test_workers_of_another_version_are_refused(
    client: Client, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A client whose rled-control differs from the workers' names every worker, runs nothing."""
    monkeypatch.setattr("rled_control.sweep.engine._version", lambda: "0.0.0+elsewhere")
    with pytest.raises(WorkerEnvironmentError) as caught:
        run_sweep(_spec(tmp_path), client, progress=False, report=False)
    assert set(caught.value.problems) == set(client.nthreads())
    assert _log_lines(tmp_path) == 0
