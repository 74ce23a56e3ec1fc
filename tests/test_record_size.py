"""The record-size rule: counts against a real run, and the refusal before allocating.

The rule's memory figures are measured in ``benchmarks/bench_record_memory.py``; here the
counts (samples, values per sample) are checked against what a run really records, and a run
whose record would not fit is refused before anything large is allocated.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from rled_control.errors import RecordTooLargeError
from rled_control.integration.settings import SimulationSettings
from rled_control.results.record_size import (
    FIXED_BYTES,
    estimate_record_size,
    output_sample_count,
)
from rled_control.simulation.recorder import output_times
from rled_control.simulation.run import record_size, run_closed_loop
from tests import spid_setup as paper


def test_output_sample_count_matches_the_output_grid() -> None:
    """output_sample_count(T, f) is len(output_times(T, f)) on a seeded sample of T and f."""
    rng = np.random.default_rng(7)
    horizons = np.concatenate([rng.uniform(0.001, 50.0, 300), [1.0, 10.0, 0.3, 2.5, 1e-3]])
    rates = np.concatenate([rng.uniform(1.0, 5000.0, 300), [1000.0, 1000.0, 30.0, 2.0, 1e3]])
    for horizon, rate in zip(horizons, rates, strict=True):
        assert output_sample_count(horizon, rate) == output_times(horizon, rate).size


def test_record_size_counts_what_the_result_holds() -> None:
    """values_per_sample and samples are those of a real run's result (plus the spare row).

    The values are the recorder's: t, q, q̇, I, I_d, u, X and every estimate the controller
    describes. In sampled mode the output rate is the rounded one (a whole number of
    controller samples).
    """
    horizon = 0.05
    result = run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), horizon, progress=False
    )
    size = record_size(paper.plant(), paper.controller(1), horizon)
    series = ("t", "q", "qd", "I", "I_d", "u", "X")
    recorded = sum(getattr(result, name).size // result.t.size for name in series) + sum(
        values.size // result.t.size for values in result.estimates.values()
    )
    assert sorted(result.estimates) == sorted(
        ("theta_J", "theta_K", "theta_L", "theta_R", "theta_KE", "theta_KN_prime")
    )
    assert size.values_per_sample == recorded
    assert size.samples == result.t.size + 1
    assert size.peak_bytes == size.samples * size.peak_bytes_per_sample + FIXED_BYTES
    settings = SimulationSettings(mode="sampled", sample_rate=1000.0, output_rate=300.0)
    sampled_run = run_closed_loop(  # output rounded to 1000 / 3 Hz
        paper.plant(),
        paper.controller(1),
        paper.initial_joints(),
        horizon,
        settings,
        progress=False,
    )
    sampled = record_size(paper.plant(), paper.controller(1), horizon, settings)
    assert sampled.samples == sampled_run.t.size + 1
    assert sampled.mode == "sampled"


def test_a_record_that_would_not_fit_is_refused_before_allocating() -> None:
    """run_closed_loop with a record 10x the available memory: RecordTooLargeError, fast.

    Nothing large is allocated (traced peak under 5 MB, well under a second); the error carries
    the sizes and suggests an output rate and a horizon that fit by the same rule.
    """
    horizon = paper.record_overflowing_horizon()
    plant, controller = paper.plant(), paper.controller(1)
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(RecordTooLargeError) as caught:
            run_closed_loop(plant, controller, paper.initial_joints(), horizon, progress=False)
        elapsed = time.perf_counter() - start
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert elapsed < 1.0 and peak < 5e6
    error = caught.value
    assert isinstance(error, MemoryError)
    assert error.peak_bytes > 9 * error.available_bytes
    message = str(error)
    assert (
        f"{error.samples:,} output samples" in message and "lower simulation.output_rate" in message
    )
    for rate, fitted_horizon in ((error.max_output_rate, horizon), (1000.0, error.max_horizon)):
        fits = estimate_record_size(
            horizon=fitted_horizon,
            output_rate=rate,
            joints=2,
            task_axes=2,
            estimate_values=error.values_per_sample - 1 - 5 * 2 - 2,
            state_size=record_size(plant, controller, 1.0).state_size,
            mode="continuous",
        )
        assert fits.peak_bytes <= error.available_bytes
