"""The simulation's two modes driven through a :class:`~rled_control.compiled.loop.CompiledLoop`.

The compiled counterparts of the pieces of :mod:`rled_control.simulation.run` that evaluate the
closed loop, with the same stops (:mod:`rled_control.integration.early_stop`) at the same points:

* :func:`solver_rhs` — the continuous mode's right-hand side for SciPy's solver, counting its
  evaluations (the stall budget) and raising ``Diverged`` on a non-finite derivative;
* :func:`record_states` — the continuous mode's recorded outputs, in batches (an interrupt
  keeps the batches done);
* :func:`run_sampled` — the sampled-data loop, in stretches of samples computed by the
  kernel that end where the Python loop shows progress and checks the wall-time budget;
  between stretches a KeyboardInterrupt arrives, and the rows recorded are kept.

The Python loop is the reference these follow sample by sample, noise draws included (one
row of m + n standard normal draws per sample: X's, then q̇'s, the order of the Python loop's
two calls).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rled_control.compiled.loop import DIVERGED, FINISHED, CompiledLoop
from rled_control.controllers.base import Controller
from rled_control.integration.early_stop import Diverged, Interrupted, Stalled, check_state
from rled_control.integration.settings import SimulationSettings
from rled_control.measurement import Measurement
from rled_control.support.interrupts import hold_from_here

__all__ = ["MAX_STRETCH", "record_states", "run_sampled", "solver_rhs", "store_sampled_records"]

#: Most samples the kernel computes between two returns to Python (an interrupt's latency).
MAX_STRETCH = 2048


def solver_rhs(
    loop: CompiledLoop, evaluations: list[int]
) -> Callable[[float, np.ndarray], np.ndarray]:
    """The closed loop's right-hand side f(t, x) for SciPy, counting into ``evaluations[0]``."""
    kernel_rhs = loop.rhs
    size = loop.size

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        evaluations[0] += 1
        dx = np.empty(size)
        if not kernel_rhs(t, x, dx):
            raise Diverged(t, np.array(x, dtype=float), "non-finite state derivative")
        return dx

    return rhs


def record_states(
    loop: CompiledLoop,
    controller: Controller,
    times: np.ndarray,
    states: np.ndarray,
    recorder: Any,
    batch: int,
    bar: Any = None,
) -> None:
    """Add the recorded states' outputs (X, I_d, applied u, estimates) to ``recorder``.

    In batches of ``batch`` samples, each added whole (``simulation._record_states``);
    ``bar`` (a tqdm bar, or None) advances by each batch.
    """
    n, split = loop.n, loop.plant_size
    for start in range(0, times.size, batch):
        block = states[start : start + batch]
        X, desired, voltage = loop.outputs(block)  # noqa: N806 (paper symbol)
        measured = Measurement(X, block[:, :n], block[:, n : 2 * n], block[:, 2 * n : split])
        estimates = controller.estimates_many(block[:, split:])
        recorder.add_many(times[start : start + batch], measured, desired, voltage, estimates)
        recorder.controller_state = np.array(block[-1, split:])
        if bar is not None:
            bar.update(block.shape[0])


def store_sampled_records(
    recorder: Any,
    controller: Controller,
    n: int,
    split: int,
    records: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    recorded: int,
) -> None:
    """Add the first ``recorded`` rows of a sampled run's raw records to ``recorder``.

    ``records`` are the times, closed-loop states, true X, I_d and applied u per row.
    """
    times, states, X, desired, voltage = records  # noqa: N806 (paper symbol)
    plant_states = states[:recorded, :split]
    measurements = Measurement(
        X[:recorded], plant_states[:, :n], plant_states[:, n : 2 * n], plant_states[:, 2 * n :]
    )
    recorder.add_many(
        times[:recorded],
        measurements,
        desired[:recorded],
        voltage[:recorded],
        controller.estimates_many(states[:recorded, split:]),
    )
    if recorded:
        recorder.controller_state = states[recorded - 1, split:].copy()


def run_sampled(
    loop: CompiledLoop,
    controller: Controller,
    plant_state0: np.ndarray,
    controller_state0: np.ndarray,
    horizon: float,
    settings: SimulationSettings,
    recorder: Any,
    bar: Any,
) -> None:
    """The sampled-data loop of ``simulation._run_sampled`` in the kernel (same samples)."""
    stride, sample_rate, substeps = settings.output_stride, settings.sample_rate, settings.substeps
    noise = settings.noise
    max_state, max_joint_velocity = settings.max_state, settings.max_joint_velocity
    n, m, split = loop.n, loop.m, loop.plant_size
    period = 1.0 / sample_rate
    count = int(math.ceil(horizon * sample_rate - 1e-9))
    rng = None if noise is None else np.random.default_rng(noise.seed)
    progress_every = max(1, count // 100)
    wall_limit = settings.max_wall_time
    started = time.perf_counter()

    size = count // stride + 2
    records = (
        np.empty(size),
        np.empty((size, split + controller_state0.size)),
        np.empty((size, m)),
        np.empty((size, n)),
        np.empty((size, n)),
    )
    recorded = 0
    xp = np.array(plant_state0, dtype=float)
    xc = np.array(controller_state0, dtype=float)

    def state_after(sample: int) -> tuple[float, np.ndarray]:
        """The time and state after ``sample``'s update (xp, xc hold them)."""
        t = min(sample * period, horizon)
        return t + min(period, horizon - t), np.concatenate((xp, xc))

    try:
        check_state(0.0, np.concatenate((xp, xc)), n, max_state, max_joint_velocity)
        first = 0
        while True:
            boundary = -(-first // progress_every) * progress_every  # next progress sample
            last = min(count, boundary, first + MAX_STRETCH - 1)
            draws = None if rng is None else rng.standard_normal((last - first + 1, m + n))
            stretch = loop.sampled(
                xp,
                xc,
                first,
                last,
                count=count,
                period=period,
                horizon=horizon,
                substeps=substeps,
                stride=stride,
                noise=draws,
                position_std=0.0 if noise is None else noise.position_std,
                velocity_std=0.0 if noise is None else noise.velocity_std,
                max_state=max_state,
                max_joint_velocity=max_joint_velocity,
                records=records,
                recorded=recorded,
            )
            recorded = stretch.recorded
            if stretch.status == FINISHED:
                break
            if stretch.status == DIVERGED:
                t, state = state_after(stretch.sample)
                check_state(t, state, n, max_state, max_joint_velocity)
                raise Diverged(t, state, "state out of bounds")  # pragma: no cover
            if last % progress_every == 0:
                bar.update(progress_every * period)
                if wall_limit is not None and time.perf_counter() - started > wall_limit:
                    t, state = state_after(last)
                    raise Stalled(t, state, f"wall time above max_wall_time = {wall_limit:g} s")
            first = stretch.sample
    except KeyboardInterrupt as interrupt:
        # rows [:recorded] are complete (recorded moves only after a stretch returned)
        if recorded == 0:
            state0 = np.concatenate((plant_state0, controller_state0))
            raise Interrupted(0.0, state0) from interrupt
        last_row = recorded - 1
        raise Interrupted(float(records[0][last_row]), records[1][last_row].copy()) from interrupt
    finally:
        hold_from_here()  # the rows are complete: a caller's hold waits until they are stored
        store_sampled_records(recorder, controller, n, split, records, recorded)
