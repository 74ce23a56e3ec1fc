"""The wall-time limit of a run: it stops a run that runs too long, and nothing else."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from rled_control.sweep import SweepSpec, plan_sweep
from rled_control.sweep.rows import ERROR, execute_run
from rled_control.sweep.timelimit import (
    MINIMUM_SECONDS,
    SECONDS_PER_SIMULATED_SECOND,
    RunTimeLimitExceeded,
    run_time_limit,
    time_limit,
)

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


def test_a_block_past_its_limit_is_stopped() -> None:
    """A busy loop of 5 s under a 0.2 s limit is stopped within a fraction of a second."""
    start = time.monotonic()
    with pytest.raises(RunTimeLimitExceeded), time_limit(0.2):
        _spin(5.0)
    assert 0.2 <= time.monotonic() - start < 1.5


def test_a_block_within_its_limit_is_left_alone() -> None:
    """A block that ends in time is not interrupted later, and its own errors pass through."""
    with time_limit(0.3):
        _spin(0.05)
    _spin(0.6)  # the limit would have expired here
    with pytest.raises(ZeroDivisionError), time_limit(0.3):
        _ = 1 / 0
    _spin(0.5)


def test_the_limit_works_outside_the_main_thread() -> None:
    """A Dask worker runs tasks in its own threads: the limit stops a block there too."""
    caught: list[BaseException] = []

    def task() -> None:
        try:
            with time_limit(0.2):
                _spin(5.0)
        except RunTimeLimitExceeded as error:
            caught.append(error)

    thread = threading.Thread(target=task)
    thread.start()
    thread.join(timeout=5.0)
    assert not thread.is_alive() and len(caught) == 1


def test_the_default_limit_scales_with_the_horizon() -> None:
    """Default: 5 s per simulated second, at least 30 s; a given limit wins."""
    assert run_time_limit(2.0) == MINIMUM_SECONDS
    assert run_time_limit(60.0) == SECONDS_PER_SIMULATED_SECOND * 60.0
    assert run_time_limit(60.0, 7.0) == 7.0


def test_a_run_past_its_limit_is_an_error_row(monkeypatch: pytest.MonkeyPatch) -> None:
    """A simulation that does not end (here one that spins) is a row saying so."""
    monkeypatch.setattr("rled_control.scenario.simulate", lambda *a, **k: _spin(30.0))
    spec = SweepSpec(bases=[{"config": CASE1}], overrides={"horizon": 0.1}, time_limit=0.3)
    (run,) = plan_sweep(spec).runs
    start = time.monotonic()
    row = execute_run(run)
    assert time.monotonic() - start < 5.0
    assert row["status"] == ERROR and row["reason"].startswith("time limit: stopped after 0.3 s")
