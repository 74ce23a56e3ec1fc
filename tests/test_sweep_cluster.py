"""``rled-control sweep --scheduler ADDRESS`` on a real external Dask cluster.

A scheduler (``dask scheduler --host 127.0.0.1 --port 0 --scheduler-file F``) and two
workers (``dask worker ADDRESS --nthreads 1 --no-nanny``) are started as processes and
stopped by their PIDs; the sweep runs through the command line in a child process, as a user
runs it (so no default Dask client of the test process can stand in for the sweep's own).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from rled_control.sweep import read_table
from rled_control.sweep.rows import OK
from rled_control.sweep.storage import LOG_FILE

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
DASK = Path(sys.executable).with_name("dask")
START_TIMEOUT = 60.0  # [s] for the scheduler to write its file and the workers to join


def _stop(processes: list[subprocess.Popen[bytes]]) -> None:
    """SIGTERM each process by its PID, then SIGKILL whichever is still alive after 10 s."""
    for process in processes:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGTERM)
    for process in processes:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()


def _workers_joined(scheduler_file: Path, count: int) -> bool:
    """Whether ``count`` workers are registered (a client of the test, closed at once)."""
    from distributed import Client

    with Client(scheduler_file=str(scheduler_file), timeout=5, set_as_default=False) as client:
        return len(client.scheduler_info(n_workers=-1)["workers"]) >= count


@pytest.fixture
def external_scheduler(tmp_path: Path) -> Iterator[str]:
    """The address of a scheduler with two single-thread workers, all stopped by PID after."""
    scheduler_file = tmp_path / "scheduler.json"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    started: list[subprocess.Popen[bytes]] = []
    try:
        started.append(
            subprocess.Popen(
                [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0"]
                + ["--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(scheduler_file)],
                stdout=subprocess.DEVNULL,
                stderr=(logs / "scheduler.log").open("wb"),
            )
        )
        deadline = time.monotonic() + START_TIMEOUT
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            if started[0].poll() is not None:
                raise AssertionError((logs / "scheduler.log").read_text())
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written in one go, but let it land
        address = json.loads(scheduler_file.read_text())["address"]
        for index in range(2):
            started.append(
                subprocess.Popen(
                    [str(DASK), "worker", address, "--nthreads", "1", "--no-nanny"]
                    + ["--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"],
                    stdout=subprocess.DEVNULL,
                    stderr=(logs / f"worker{index}.log").open("wb"),
                )
            )
        while not _workers_joined(scheduler_file, 2):
            if time.monotonic() > deadline:
                raise AssertionError("the two workers did not join the scheduler")
            time.sleep(0.2)
        yield address
    finally:
        _stop(started[::-1])  # workers first, then the scheduler


@pytest.mark.slow
def test_a_sweep_runs_on_an_external_scheduler_through_the_command_line(
    external_scheduler: str, tmp_path: Path
) -> None:
    """--scheduler ADDRESS: every run is done on the cluster's workers; exit 0, no traceback."""
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "rled_control.cli", "sweep", str(CASE1)]
    command += ["--kinematic-error", "0.1", "0.3", "--seeds", "2", "--horizon", "0.3"]
    command += ["--set", "simulation.mode=sampled", "--scheduler", external_scheduler]
    command += ["--out", str(out), "--no-progress", "--no-report"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "4 runs: 4 ok" in done.stdout
    table = read_table(out)
    assert len(table) == 4 and (table["status"] == OK).all()
    assert len((out / LOG_FILE).read_text().splitlines()) == 4


@pytest.mark.slow
def test_a_successful_local_cluster_sweep_prints_no_traceback(tmp_path: Path) -> None:
    """A local cluster (--workers 2) started and closed by the command prints nothing more.

    Exit 0 and stderr holds the command's own line only: no traceback of a worker, the
    scheduler or the client (e.g. a worker's failed heartbeat while the cluster closes).
    """
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "rled_control.cli", "sweep", str(CASE1)]
    command += ["--kinematic-error", "0.1", "0.3", "--seeds", "2", "--horizon", "0.3"]
    command += ["--set", "simulation.mode=sampled", "--workers", "2"]
    command += ["--out", str(out), "--no-progress", "--no-report"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert done.stderr.splitlines() == [f"rled-control sweep: paper_case1 → {out}/"]
    assert (read_table(out)["status"] == OK).all()
