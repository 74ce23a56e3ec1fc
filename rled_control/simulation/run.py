r"""Closed-loop simulation of an RLED plant and a controller, continuous or sampled-data.

:func:`run_closed_loop` is the entry point: it checks the arguments, sizes the record, picks
the backend, runs one of two modes into a :class:`~rled_control.simulation.recorder.Recorder`
and turns the early stops into the public errors.

``"continuous"`` (:mod:`rled_control.simulation.continuous`)
    The plant state and the controller state form one ODE integrated by a SciPy solver
    (``method``: LSODA, Radau, BDF, RK45, DOP853, RK23) stepped manually, so that output
    samples come from its dense output and a divergence is caught with the record up to
    that point.

``"sampled"`` (:mod:`rled_control.simulation.sampled`)
    A digital controller at ``sample_rate``: at each sample it measures (optionally with
    noise), computes the voltage, holds it (zero-order hold) and advances its own state by
    one forward-Euler step (:meth:`Controller.advance`); the plant is integrated between
    samples by fixed-step RK4 with ``substeps`` steps per sample. Optionally X comes from a
    :class:`~rled_control.plant.camera.Camera` (``settings.camera``) with its own rate, latency and
    jitter: the controller holds, or predicts forward, the newest delivered frame.

How to integrate is one value, :class:`~rled_control.integration.settings.SimulationSettings`. The
run writes its :class:`~rled_control.results.record.RunRecord` (arm, motors, damping, controller,
settings, initial state, horizon) into the result, and records exactly the estimates the controller
describes (:attr:`Controller.estimate_info`).

Divergence (a non-finite state, a state entry beyond ``max_state``, or a joint velocity
beyond ``max_joint_velocity``) raises :class:`~rled_control.errors.SimulationDivergedError`
carrying the time, the state and the partial :class:`SimulationResult`. An interrupt
(``KeyboardInterrupt``: Ctrl-C) raises :class:`~rled_control.errors.SimulationInterruptedError`
(itself a ``KeyboardInterrupt``) carrying the same, so the samples already computed are kept;
its result's :attr:`~SimulationResult.divergence` has a reason that starts with
``"interrupted"``. For a caller that holds the stop signals
(:func:`~rled_control.support.interrupts.hold_signals` with ``held=False``, as ``rled-control run``
does), the setup, the integration and the continuous mode's recording stop at once and keep
what they computed, and from the end of the integration on
(:func:`~rled_control.support.interrupts.hold_from_here`) everything else waits for the record to be
complete: the sampled mode's copy of its rows, the result's arrays.

Which code computes the loop is ``settings.backend``
(:func:`rled_control.compiled.selection.choose_backend`): by default the compiled kernel of
:mod:`rled_control.compiled` when it implements the run (it is then SciPy's right-hand side,
or the whole sampled loop, with the same checks at the same points), else the Python code of the
modules named above; the record's :class:`~rled_control.results.record.BackendRecord` says
which and why.

Before anything is allocated, the record's size (:func:`record_size`) is checked against the
memory available (:func:`rled_control.results.record_size.check_record_size`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from rled_control.compiled.selection import BackendChoice, choose_backend
from rled_control.controllers.base import Controller
from rled_control.errors import (
    InvalidParameterError,
    SimulationDivergedError,
    SimulationInterruptedError,
    SimulationStalledError,
)
from rled_control.integration.early_stop import Diverged as _Diverged
from rled_control.integration.early_stop import Interrupted as _Interrupted
from rled_control.integration.early_stop import Stalled as _Stalled
from rled_control.integration.early_stop import interruption_reason
from rled_control.integration.settings import (
    MODES,
    SOLVERS,
    MeasurementNoise,
    SimulationSettings,
    check_sample_counts,
    require_horizon,
)
from rled_control.plant.rled_plant import RLEDPlant, SelfSteppingPlant
from rled_control.results.record import BackendRecord, RunRecord, ScenarioRecord
from rled_control.results.record_size import (
    RecordSize,
    available_memory,
    check_record_size,
    estimate_record_size,
)
from rled_control.results.result import Divergence, SimulationResult
from rled_control.simulation.closed_loop import ClosedLoop
from rled_control.simulation.continuous import run_continuous
from rled_control.simulation.recorder import PROGRESS_DELAY, Recorder, output_times
from rled_control.simulation.sampled import run_sampled

__all__ = [
    "MODES",
    "SOLVERS",
    "MeasurementNoise",
    "SimulationSettings",
    "record_size",
    "run_closed_loop",
]


def _engine_backend(engine: str, settings: SimulationSettings) -> BackendChoice:
    """The Python loop for a plant another engine steps (``plant.engine``), or why not.

    Raises:
        InvalidParameterError: the continuous mode (the engine steps its own plant with its own
            integrator and contact solver, which is no right-hand side for an ODE solver), or
            ``backend: compiled`` (the compiled kernel holds the Pinocchio plant only).
    """
    if settings.mode == "continuous":
        raise InvalidParameterError(
            "settings.mode",
            settings.mode,
            f"the {engine} engine runs in sampled mode only: it steps its own plant with its "
            "own integrator and contact solver between samples",
        )
    if settings.backend == "compiled":
        raise InvalidParameterError(
            "settings.backend",
            settings.backend,
            f"the compiled kernel holds the Pinocchio plant only; use auto or python with the "
            f"{engine} engine",
        )
    return BackendChoice(BackendRecord("python", f"plant engine {engine}"), None)


def record_size(
    plant: RLEDPlant,
    controller: Controller,
    horizon: float,
    settings: SimulationSettings | None = None,
) -> RecordSize:
    """The size of the record :func:`run_closed_loop` would keep, without allocating it.

    The record holds, per output sample (at :attr:`SimulationSettings.recorded_rate`), the
    time, q, q̇, I, I_d, u (n each), X (m) and every estimate the controller describes
    (:attr:`Controller.estimate_info`); the closed-loop state has the plant's and the
    controller's entries. :func:`run_closed_loop` checks it against the memory available
    before it allocates anything (:func:`rled_control.results.record_size.check_record_size`).
    Arguments as there.

    Raises:
        SampleCountError: the horizon and the rates give more samples than a run counts
            (:func:`rled_control.integration.settings.check_sample_counts`).
    """
    settings = SimulationSettings() if settings is None else settings
    check_sample_counts(horizon, settings)
    controller_state = np.asarray(controller.initial_state(), dtype=float)
    return estimate_record_size(
        horizon=horizon,
        output_rate=settings.recorded_rate,
        joints=plant.n,
        task_axes=plant.m,
        estimate_values=sum(info.size for info in controller.estimate_info),
        state_size=plant.state_size + controller_state.size,
        mode=settings.mode,
    )


def run_closed_loop(
    plant: RLEDPlant,
    controller: Controller,
    q0: ArrayLike,
    horizon: float,
    settings: SimulationSettings | None = None,
    *,
    progress: bool | None = None,
    metadata: dict[str, Any] | None = None,
    qd0: ArrayLike | None = None,
    I0: ArrayLike | None = None,  # noqa: N803 (paper symbol)
    controller_state0: ArrayLike | None = None,
    scenario: ScenarioRecord | None = None,
) -> SimulationResult:
    """Simulate the closed loop of ``plant`` and ``controller`` for ``horizon`` seconds.

    The run starts from rest at q0 (DESIGN A9: q̇ = 0, I = 0) with the controller at its
    initial state, unless ``qd0``, ``I0`` and ``controller_state0`` say otherwise: a run
    continues another from its last sample with ``q0, qd0, I0 = r.q[-1], r.qd[-1], r.I[-1]``
    and ``controller_state0 = r.final_controller_state``
    (:func:`rled_control.simulation.setpoints.run_setpoints` does so).

    Args:
        plant: the true RLED plant.
        controller: the controller (sees only ``plant.measure`` and its own state).
        q0: initial joint positions (n,). [rad] or [m]
        horizon: simulated duration (> 0). [s]
        settings: how to integrate (mode, solver, tolerances, rates, noise, divergence
            bounds); the defaults of :class:`SimulationSettings` when ``None``.
        progress: show a tqdm bar: None = only once the run has taken more than
            :data:`PROGRESS_DELAY` s of wall time, True = always, False = never.
        metadata: the caller's own JSON-able notes, stored as ``result.metadata``.
        qd0: initial joint velocities (default zero). [rad/s]
        I0: initial currents (default zero). [A]
        controller_state0: initial controller state (state_size,); default
            ``controller.initial_state()``.
        scenario: what the run's scenario knows (name, YAML, true θ_J), for the record.

    Returns:
        The :class:`SimulationResult` (true X, q, q̇, I; controller I_d, applied u, the
        controller's estimates) with its :class:`~rled_control.results.record.RunRecord`.

    Raises:
        InvalidParameterError: a bad horizon (not finite, or below :data:`MIN_HORIZON`) or
            q0 shape, a controller_state0 of the wrong shape or not finite, a predicting
            camera with a controller that has no believed kinematics (the settings check
            their own).
        RecordTooLargeError: the record (:func:`record_size`) would not fit in the memory
            available; raised before anything is allocated.
        SimulationDivergedError: the loop diverged; ``.result`` holds the record up to then
            (``truncated=True``); :class:`~rled_control.errors.SimulationStalledError` when
            the solver stalled.
        SimulationInterruptedError: a ``KeyboardInterrupt`` (Ctrl-C) arrived while
            simulating; ``.result`` holds the record up to then (``truncated=True``, its
            ``divergence`` of kind ``"interrupted"``). It is itself a ``KeyboardInterrupt``.
    """
    settings = SimulationSettings() if settings is None else settings
    if not isinstance(settings, SimulationSettings):
        raise InvalidParameterError("settings", settings, "must be a SimulationSettings")
    horizon = require_horizon(horizon)
    size = record_size(plant, controller, horizon, settings)
    check_record_size(
        size, horizon=horizon, output_rate=settings.output_rate, available=available_memory()
    )

    engine = plant.engine
    if engine != "pinocchio":
        backend = _engine_backend(engine, settings)
    else:
        backend = choose_backend(plant, controller, settings)
    n = plant.n
    zeros = np.zeros(n)
    qd0 = zeros if qd0 is None else qd0
    I0 = zeros if I0 is None else I0  # noqa: N806 (paper symbol)
    plant_state0 = plant.pack_state(q0, qd0, I0)
    given_state0 = controller_state0
    controller_state0 = np.array(
        controller.initial_state() if given_state0 is None else given_state0, dtype=float
    )
    if controller_state0.shape != (controller.state_size,) or not np.all(
        np.isfinite(controller_state0)
    ):
        raise InvalidParameterError(
            "controller_state0",
            given_state0,
            f"must be {controller.state_size} finite values (the controller state)",
        )
    record = RunRecord.of(
        plant,
        controller,
        q0=plant_state0[:n],
        qd0=plant_state0[n : 2 * n],
        I0=plant_state0[2 * n :],
        horizon=horizon,
        settings=settings,
        controller_state0=None if given_state0 is None else controller_state0,
        scenario=scenario,
        backend=backend.record,
    )
    blocks = {info.name: info.size for info in controller.estimate_info}
    times = output_times(horizon, settings.recorded_rate)
    recorder = Recorder(times.size + 1, n, plant.m, blocks)
    notes = dict(metadata or {})
    clock = time.perf_counter()

    def finish(divergence: Divergence | None = None) -> SimulationResult:
        if isinstance(plant, SelfSteppingPlant):  # what the engine adds (contacts, temperatures)
            notes["engine"] = plant.report()
        return recorder.result(record, notes, time.perf_counter() - clock, divergence)

    mode = settings.mode
    bar = tqdm(
        total=horizon,
        unit="s",
        unit_scale=False,
        desc=f"simulating ({mode})",
        delay=PROGRESS_DELAY if progress is None else 0.0,
        disable=progress is False,
        leave=False,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]",
    )
    loop = ClosedLoop(
        plant,
        controller,
        plant_state0,
        controller_state0,
        horizon,
        settings,
        recorder,
        bar,
        backend.loop,
        progress,
        clock,
    )
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if mode == "continuous":
                run_continuous(loop, times)
            else:
                run_sampled(loop)
    except _Diverged as diverged:
        partial = finish(Divergence(time=diverged.t, reason=diverged.reason))
        raise SimulationDivergedError(
            diverged.t, diverged.state, diverged.reason, result=partial
        ) from None
    except _Stalled as stalled:
        partial = finish(Divergence(time=stalled.t, reason=f"stalled: {stalled.reason}"))
        raise SimulationStalledError(
            stalled.t, stalled.state, stalled.reason, result=partial
        ) from None
    except _Interrupted as interrupted:
        reason = interruption_reason(interrupted.__cause__)
        partial = finish(Divergence(time=interrupted.t, reason=reason))
        raise SimulationInterruptedError(
            interrupted.t, interrupted.state, result=partial
        ) from interrupted.__cause__
    finally:
        bar.close()
    return finish()
