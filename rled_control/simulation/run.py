r"""Closed-loop simulation of an RLED plant and a controller, continuous or sampled-data.

Two modes:

``"continuous"``
    The plant state and the controller state form one ODE

    .. math::

        \frac{d}{dt}\begin{pmatrix} x_p \\ \xi \end{pmatrix} =
        \begin{pmatrix} f_p(x_p, \operatorname{clip}(u(h(x_p), \xi))) \\
        f_c(h(x_p), \xi) \end{pmatrix}

    integrated by a SciPy ODE solver (``method``: LSODA, Radau, BDF, RK45, DOP853, RK23)
    stepped manually, so that output samples come from its dense output and a divergence is
    caught with the record up to that point.

``"sampled"``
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
or the whole sampled loop, with the same checks at the same points), else the code of this
module; the record's :class:`~rled_control.results.record.BackendRecord` says which and why.

Before anything is allocated, the record's size (:func:`record_size`) is checked against the
memory available (:func:`rled_control.results.record_size.check_record_size`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from rled_control.compiled.drive import record_states, run_sampled, solver_rhs
from rled_control.compiled.drive import store_sampled_records as _store_sampled_records
from rled_control.compiled.loop import CompiledLoop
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
from rled_control.integration.early_stop import check_state as _check
from rled_control.integration.early_stop import interruption_reason
from rled_control.integration.settings import (
    MODES,
    SOLVERS,
    MeasurementNoise,
    SimulationSettings,
    check_sample_counts,
    require_horizon,
)
from rled_control.plant.camera import CameraFeed, CameraFrames
from rled_control.plant.rled_plant import Measurement, RLEDPlant
from rled_control.results.record import BackendRecord, RunRecord, ScenarioRecord
from rled_control.results.record_size import (
    RecordSize,
    available_memory,
    check_record_size,
    estimate_record_size,
)
from rled_control.results.result import Divergence, SimulationResult
from rled_control.support.interrupts import hold_from_here, interruptible

__all__ = [
    "MODES",
    "SOLVERS",
    "MeasurementNoise",
    "SimulationSettings",
    "record_size",
    "run_closed_loop",
]

#: Right-hand-side evaluations a continuous run may use before the per-second stall budget
#: (:attr:`SimulationSettings.max_evaluations_per_second`) applies.
STALL_BASE_EVALUATIONS = 20_000
#: wall time [s] after which an automatic progress bar appears
PROGRESS_DELAY = 2.0
#: output samples measured and evaluated per batch when the continuous mode records its states
RECORD_BATCH = 4096


class _Recorder:
    """Preallocated output arrays, filled in blocks of output samples."""

    def __init__(self, count: int, n: int, m: int, blocks: dict[str, int]) -> None:
        self.count = 0
        self.t = np.empty(count)
        self.q = np.empty((count, n))
        self.qd = np.empty((count, n))
        self.I = np.empty((count, n))  # noqa: E741
        self.I_d = np.empty((count, n))
        self.u = np.empty((count, n))
        self.X = np.empty((count, m))
        self.blocks = {name: np.empty((count, size)) for name, size in blocks.items()}
        self.controller_state: np.ndarray | None = None  # at the last recorded sample
        self.camera_frames: CameraFrames | None = None

    def add_many(
        self,
        t: np.ndarray,
        measurements: Measurement,
        desired_current: np.ndarray,
        voltage: np.ndarray,
        estimates: Any,
    ) -> None:
        """Append len(t) samples: true measurements, controller I_d, applied u, estimates."""
        i = self.count
        k = i + t.size
        self.t[i:k] = t
        self.q[i:k] = measurements.q
        self.qd[i:k] = measurements.qd
        self.I[i:k] = measurements.I
        self.X[i:k] = measurements.X
        self.I_d[i:k] = desired_current
        self.u[i:k] = voltage
        for name, array in self.blocks.items():
            array[i:k] = getattr(estimates, name)
        self.count = k

    def result(
        self,
        record: RunRecord,
        metadata: dict[str, Any],
        wall_time: float,
        divergence: Divergence | None,
    ) -> SimulationResult:
        k = self.count
        series = {name: getattr(self, name)[:k] for name in ("t", "q", "qd", "I", "I_d", "u")}
        return SimulationResult(
            X=self.X[:k],
            e=self.X[:k] - np.array(record.target),
            estimates={name: block[:k] for name, block in self.blocks.items()},
            record=record,
            metadata=metadata,
            truncated=divergence is not None,
            wall_time=wall_time,
            divergence=divergence,
            final_controller_state=self.controller_state,
            camera_frames=self.camera_frames,
            **series,
        )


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


def _output_times(horizon: float, rate: float) -> np.ndarray:
    count = int(math.floor(horizon * rate + 1e-9))
    times = np.arange(count + 1) / rate
    if horizon - times[-1] > 1e-12 * max(1.0, horizon):
        times = np.append(times, horizon)
    return times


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
            (:func:`rled_control.simulation.settings.check_sample_counts`).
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


@dataclass(frozen=True)
class _Loop:
    """What one run's integration needs: plant, controller, initial states, settings, output."""

    plant: RLEDPlant
    controller: Controller
    plant_state0: np.ndarray
    controller_state0: np.ndarray
    horizon: float
    settings: SimulationSettings
    recorder: _Recorder
    bar: Any
    kernel: CompiledLoop | None = None  # the compiled loop, or None for the Python path
    progress: bool | None = None  # the progress setting, for the recording's bar
    started: float = 0.0  # time.perf_counter() at the run's start, for the recording's bar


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

    engine = getattr(plant, "engine", "pinocchio")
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
    times = _output_times(horizon, settings.recorded_rate)
    recorder = _Recorder(times.size + 1, n, plant.m, blocks)
    notes = dict(metadata or {})
    clock = time.perf_counter()

    def finish(divergence: Divergence | None = None) -> SimulationResult:
        if engine != "pinocchio":  # what the engine adds (contacts, temperatures)
            notes["engine"] = plant.report()  # type: ignore[attr-defined]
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
    loop = _Loop(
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
                _run_continuous(loop, times)
            else:
                _run_sampled(loop)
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


#: A continuous-time step shorter than this fraction of the horizon is the sign of a crawl;
#: the loop then checks whether an estimate has left its projection bounds
#: (:func:`_restart_on_a_bound`).
CRAWL_STEP_FRACTION = 1e-6


def _restart_on_a_bound(
    solver: Any,
    controller: Controller,
    split: int,
    start: Callable[[float, np.ndarray], Any],
) -> Any:
    """The solver, or a new one from the projected state if a step left an estimate's bounds.

    The projections (14)-(15) switch an estimate's rate off where it reaches a bound while
    its raw rate pushes outward: the right-hand side has a kink there. A step that crosses it
    ends slightly outside; from there the projected law holds the estimate where it is, but a
    multistep method (LSODA, BDF) carries the history of the rate it had before, and near
    the kink its steps can collapse to nanoseconds (observed: a stall at 0.88 s of the
    paper's case 1 with θ̂_J redrawn at zero error). Moving the estimate onto the bound,
    which is where the exact solution of the projected law is, and restarting the solver
    without that history (one new initial step) removes the kink from the step's past. The
    loop asks only after a step shorter than :data:`CRAWL_STEP_FRACTION` of the horizon (a
    check after every step cost a quarter of a compiled paper-case run), so an estimate may
    sit outside a bound by the solver's tolerance until then, as before (the law uses it
    projected). A run whose steps never collapse, or whose estimates stay inside, is not
    touched.
    """
    head = solver.y[split:]
    projected = controller.project_state(head)
    if projected is head or np.array_equal(projected, head):
        return solver
    state = np.array(solver.y, dtype=float)
    state[split:] = projected
    return start(solver.t, state)


def _run_continuous(loop: _Loop, times: np.ndarray) -> None:
    """Integrate the closed loop as one ODE; record states at ``times`` from dense output.

    The controller outputs (I_d, u) of the recorded states are computed afterwards in
    batches (:meth:`Controller.evaluate_many`), also when the run diverges, stalls or is
    interrupted; an interrupt that comes while recording ends the record with the batches
    done.
    """
    plant, controller, horizon, bar = loop.plant, loop.controller, loop.horizon, loop.bar
    plant_state0, controller_state0 = loop.plant_state0, loop.controller_state0
    method, rtol, atol = loop.settings.method, loop.settings.rtol, loop.settings.atol
    max_step = loop.settings.max_step
    max_state, max_joint_velocity = loop.settings.max_state, loop.settings.max_joint_velocity
    n = plant.n
    split = plant.state_size
    size = split + controller_state0.size
    measure = plant.measure
    plant_derivative = plant.derivative
    step = controller.step
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage
    evaluations = [0]
    per_second = loop.settings.max_evaluations_per_second
    wall_limit = loop.settings.max_wall_time
    started = time.perf_counter()
    screen = min(max_state, max_joint_velocity) ** 2
    crawl_step = CRAWL_STEP_FRACTION * horizon

    def python_rhs(t: float, x: np.ndarray) -> np.ndarray:
        evaluations[0] += 1
        xp = x[:split]
        out = step(measure(xp), x[split:])
        dx = np.empty(size)
        dx[:split] = plant_derivative(t, xp, out.voltage if clip is None else clip(out.voltage))
        dx[split:] = out.state_derivative
        if not math.isfinite(float(dx.sum())):
            raise _Diverged(t, x.copy(), "non-finite state derivative")
        return dx

    rhs: Callable[[float, np.ndarray], np.ndarray] = python_rhs
    if loop.kernel is not None:  # the compiled right-hand side, the same checks
        rhs = solver_rhs(loop.kernel, evaluations)

    def start_solver(t0: float, y0: np.ndarray) -> Any:
        """The run's solver from (t0, y0) to the horizon (also a restart's, see above)."""
        return SOLVERS[method](rhs, t0, y0, horizon, rtol=rtol, atol=atol, max_step=max_step)

    states = np.empty((times.size, size))
    x0 = np.concatenate((plant_state0, controller_state0))
    states[0] = x0
    index = 1
    solver = None
    interrupt: KeyboardInterrupt | None = None
    try:
        _check(0.0, x0, n, max_state, max_joint_velocity)
        solver = start_solver(0.0, x0)
        shown = 0.0
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                raise _Diverged(
                    solver.t, np.asarray(solver.y).copy(), f"ODE solver failed: {message}"
                )
            # cheap screen, as in sampled mode: ‖y‖² ≤ bound² keeps every entry in bounds
            if not float(solver.y.dot(solver.y)) <= screen:
                _check(solver.t, solver.y, n, max_state, max_joint_velocity)
            if evaluations[0] > STALL_BASE_EVALUATIONS + per_second * solver.t:
                raise _Stalled(
                    solver.t,
                    np.asarray(solver.y).copy(),
                    f"{evaluations[0]} right-hand-side evaluations for {solver.t:.4g} s "
                    f"simulated (budget {STALL_BASE_EVALUATIONS} + {per_second:g}/s; last "
                    f"step {solver.step_size:.3g} s)",
                )
            if wall_limit is not None and time.perf_counter() - started > wall_limit:
                raise _Stalled(
                    solver.t,
                    np.asarray(solver.y).copy(),
                    f"wall time above max_wall_time = {wall_limit:g} s",
                )
            if index < times.size and times[index] <= solver.t:
                dense = solver.dense_output()
                stop = int(np.searchsorted(times, solver.t, side="right"))
                if times[stop - 1] == solver.t:
                    states[index : stop - 1] = dense(times[index : stop - 1]).T
                    states[stop - 1] = solver.y
                else:
                    states[index:stop] = dense(times[index:stop]).T
                index = stop
            if solver.t - shown >= 0.01 * horizon or solver.status != "running":
                bar.update(solver.t - shown)
                shown = solver.t
            if solver.status == "running" and solver.step_size < crawl_step:
                solver = _restart_on_a_bound(solver, controller, split, start_solver)
        states[index:] = solver.y  # the solver stopped at t_bound = horizon
        index = times.size
    except KeyboardInterrupt as caught:
        interrupt = caught  # states[:index] are complete (index moves only after a block is stored)
    finally:
        hold_from_here()  # a caller's hold waits from here, except while recording
        bar.close()
        recorder = loop.recorder
        start = recorder.count
        try:
            elapsed = time.perf_counter() - loop.started
            with interruptible(), _progress_bar(loop.progress, index, elapsed) as recording:
                _record_states(
                    plant,
                    controller,
                    times[:index],
                    states[:index],
                    recorder,
                    loop.kernel,
                    recording,
                )
        except KeyboardInterrupt as late:
            # while recording: the record ends with the batches done
            interrupt = interrupt if interrupt is not None else late
            index = recorder.count - start
            solver = None
    if interrupt is not None:
        if solver is not None:
            raise _Interrupted(float(solver.t), np.asarray(solver.y).copy()) from interrupt
        last = max(index - 1, 0)
        raise _Interrupted(float(times[last]), states[last].copy()) from interrupt


def _progress_bar(progress: bool | None, samples: int, elapsed: float) -> Any:
    """The recording's progress bar over ``samples``, shown as the integration's is.

    With ``progress`` None it appears once the run (``elapsed`` [s] of it before the
    recording) has taken :data:`PROGRESS_DELAY` s of wall time: at once after a long
    integration.
    """
    return tqdm(
        total=samples,
        unit=" samples",
        desc="recording",
        delay=max(PROGRESS_DELAY - elapsed, 0.0) if progress is None else 0.0,
        disable=progress is False,
        leave=False,
    )


def _record_states(
    plant: RLEDPlant,
    controller: Controller,
    times: np.ndarray,
    states: np.ndarray,
    recorder: _Recorder,
    kernel: CompiledLoop | None = None,
    bar: Any = None,
) -> None:
    """Measure the recorded closed-loop states and evaluate the controller on all of them.

    In batches of :data:`RECORD_BATCH` samples, each added to the recorder whole: an
    interrupt leaves the batches done, and the temporaries stay the size of one batch. With
    ``kernel`` the compiled loop evaluates them (:func:`rled_control.compiled.drive.record_states`).
    ``bar`` (a tqdm bar, or None) advances by each batch.
    """
    if kernel is not None:
        record_states(kernel, controller, times, states, recorder, RECORD_BATCH, bar)
        return
    split = plant.state_size
    limit = plant.actuators.voltage_limit
    for start in range(0, times.size, RECORD_BATCH):
        block = states[start : start + RECORD_BATCH]
        measured = [plant.measure(x) for x in block[:, :split]]
        batch = Measurement(*(np.array(values) for values in zip(*measured, strict=True)))
        controller_states = block[:, split:]
        output = controller.evaluate_many(batch.X, batch.q, batch.qd, batch.I, controller_states)
        voltage = np.asarray(output.voltage, dtype=float)
        if limit is not None:  # the batch form of Actuators.clip_voltage
            voltage = np.clip(voltage, -limit, limit)
        estimates = controller.estimates_many(controller_states)
        recorder.add_many(
            times[start : start + RECORD_BATCH], batch, output.desired_current, voltage, estimates
        )
        recorder.controller_state = np.array(controller_states[-1])
        if bar is not None:
            bar.update(block.shape[0])


def _rk4(
    derivative: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    t: float,
    x: np.ndarray,
    u: np.ndarray,
    h: float,
) -> np.ndarray:
    """One classical Runge-Kutta step of dx/dt = f(t, x, u) with u held (a new array)."""
    half = 0.5 * h
    k1 = derivative(t, x, u)
    k2 = derivative(t + half, x + half * k1, u)
    k3 = derivative(t + half, x + half * k2, u)
    k4 = derivative(t + h, x + h * k3, u)
    k2 += k3
    k2 *= 2.0
    k1 += k2
    k1 += k4
    k1 *= h / 6.0
    k1 += x
    return k1


def _run_sampled(loop: _Loop) -> None:
    """Digital controller with zero-order hold; the plant by fixed-step RK4 between samples."""
    plant, controller, horizon, bar = loop.plant, loop.controller, loop.horizon, loop.bar
    if loop.kernel is not None:  # the same loop in the compiled kernel
        run_sampled(
            loop.kernel,
            controller,
            loop.plant_state0,
            loop.controller_state0,
            horizon,
            loop.settings,
            loop.recorder,
            bar,
        )
        return
    plant_state0, controller_state0 = loop.plant_state0, loop.controller_state0
    settings = loop.settings
    stride, sample_rate, substeps = settings.output_stride, settings.sample_rate, settings.substeps
    noise: MeasurementNoise | None = settings.noise
    max_state, max_joint_velocity = settings.max_state, settings.max_joint_velocity
    n = plant.n
    split = plant.state_size
    measure = plant.measure
    plant_derivative = plant.derivative
    step = controller.step
    advance = controller.advance
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage
    period = 1.0 / sample_rate
    count = int(math.ceil(horizon * sample_rate - 1e-9))
    rng = None if noise is None else np.random.default_rng(noise.seed)
    camera = None
    if settings.camera is not None:  # X from the camera's precomputed schedule
        believed = getattr(controller, "believed_velocity", None)
        camera = CameraFeed(settings.camera, sample_rate, count, plant.m, believed)
    progress_every = max(1, count // 100)
    screen = min(max_state, max_joint_velocity) ** 2
    wall_limit = settings.max_wall_time
    started = time.perf_counter()

    # raw per-output-sample records, split into the result's series at the end
    size = count // stride + 2
    record_t = np.empty(size)
    record_x = np.empty((size, split + controller_state0.size))
    record_X = np.empty((size, plant.m))
    record_I_d = np.empty((size, n))
    record_u = np.empty((size, n))
    recorded = 0

    xp = plant_state0.copy()
    xc = controller_state0.copy()
    # a plant another engine steps (MuJoCo) advances itself over each sample period
    advance_plant = getattr(plant, "advance", None)
    if advance_plant is not None:
        plant.begin(xp)  # type: ignore[attr-defined]
    try:
        _check(0.0, np.concatenate((xp, xc)), n, max_state, max_joint_velocity)
        for k in range(count + 1):
            t = min(k * period, horizon)
            truth = measure(xp)
            seen = truth
            if rng is not None and noise is not None:
                seen = Measurement(
                    truth.X + noise.position_std * rng.standard_normal(truth.X.shape),
                    truth.q,
                    truth.qd + noise.velocity_std * rng.standard_normal(n),
                    truth.I,
                )
            if camera is not None:
                seen = camera.measure(k, seen, xc)
            out = step(seen, xc)
            u = out.voltage if clip is None else clip(out.voltage)
            if k % stride == 0 or k == count:
                record_t[recorded] = t
                record_x[recorded, :split] = xp
                record_x[recorded, split:] = xc
                record_X[recorded] = truth.X
                record_I_d[recorded] = out.desired_current
                record_u[recorded] = u
                recorded += 1
            if k == count:
                break
            dt = min(period, horizon - t)
            if advance_plant is not None:
                xp = advance_plant(t, xp, u, dt)
            else:
                h = dt / substeps
                for j in range(substeps):
                    xp = _rk4(plant_derivative, t + j * h, xp, u, h)
            xc = advance(xc, out.state_derivative, dt)
            # cheap screen: ‖x‖² ≤ bound² implies every entry (and q̇) within its bound, and a
            # NaN or inf makes it fail; only then run the exact check
            if not float(xp.dot(xp)) + float(xc.dot(xc)) <= screen:
                _check(t + dt, np.concatenate((xp, xc)), n, max_state, max_joint_velocity)
            if k % progress_every == 0:
                bar.update(progress_every * period)
                if wall_limit is not None and time.perf_counter() - started > wall_limit:
                    raise _Stalled(
                        t + dt,
                        np.concatenate((xp, xc)),
                        f"wall time above max_wall_time = {wall_limit:g} s",
                    )
    except KeyboardInterrupt as interrupt:
        # rows [:recorded] are complete (recorded moves only after a row is stored)
        if recorded == 0:
            state0 = np.concatenate((plant_state0, controller_state0))
            raise _Interrupted(0.0, state0) from interrupt
        last = recorded - 1
        raise _Interrupted(float(record_t[last]), record_x[last].copy()) from interrupt
    finally:
        hold_from_here()  # the rows are complete: a caller's hold waits until they are stored
        records = (record_t, record_x, record_X, record_I_d, record_u)
        _store_sampled_records(loop.recorder, controller, n, split, records, recorded)
        if camera is not None:
            loop.recorder.camera_frames = camera.frames()
