r"""The continuous-time mode: plant and controller as one ODE, stepped by a SciPy solver.

The plant state and the controller state form one ODE

.. math::

    \frac{d}{dt}\begin{pmatrix} x_p \\ \xi \end{pmatrix} =
    \begin{pmatrix} f_p(x_p, \operatorname{clip}(u(h(x_p), \xi))) \\
    f_c(h(x_p), \xi) \end{pmatrix}

integrated by a SciPy ODE solver (``method``: LSODA, Radau, BDF, RK45, DOP853, RK23) stepped
manually (:func:`run_continuous`), so that output samples come from its dense output and a
divergence is caught with the record up to that point; the solver's evaluations are budgeted
(:data:`STALL_BASE_EVALUATIONS` and the settings' rate), and a crawl next to a projection
bound restarts it (:func:`restart_on_a_bound`). The controller outputs of the recorded states
are computed afterwards, in batches of :data:`RECORD_BATCH` (:func:`record_outputs`). With a
compiled kernel (:mod:`rled_control.compiled.drive`) the right-hand side and the recording are
the kernel's, with the same checks at the same points; and for the stiff methods (BDF, Radau,
LSODA) the integration too, unless ``integrator: scipy``: the kernel's BDF steps between output
samples with no Python in the loop (:class:`rled_control.compiled.integrate.KernelSolver`,
the same checks in the same order, the same restart at a projection bound).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rled_control.compiled import drive as compiled
from rled_control.compiled.integrate import KernelSolver, integrates_in_kernel
from rled_control.compiled.loop import CompiledLoop
from rled_control.controllers.base import Controller
from rled_control.integration.early_stop import Diverged as _Diverged
from rled_control.integration.early_stop import Interrupted as _Interrupted
from rled_control.integration.early_stop import Stalled as _Stalled
from rled_control.integration.early_stop import check_state as _check
from rled_control.integration.settings import SOLVERS
from rled_control.measurement import Measurement
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.simulation.closed_loop import ClosedLoop
from rled_control.simulation.recorder import Recorder, progress_bar
from rled_control.support.interrupts import hold_from_here, interruptible

__all__ = [
    "CRAWL_STEP_FRACTION",
    "RECORD_BATCH",
    "STALL_BASE_EVALUATIONS",
    "record_outputs",
    "restart_on_a_bound",
    "run_continuous",
]

#: Right-hand-side evaluations a continuous run may use before the per-second stall budget
#: (:attr:`SimulationSettings.max_evaluations_per_second`) applies.
STALL_BASE_EVALUATIONS = 20_000
#: output samples measured and evaluated per batch when the continuous mode records its states
RECORD_BATCH = 4096
#: A continuous-time step shorter than this fraction of the horizon is the sign of a crawl;
#: the loop then checks whether an estimate has left its projection bounds
#: (:func:`restart_on_a_bound`).
CRAWL_STEP_FRACTION = 1e-6


def restart_on_a_bound(
    solver: Any,
    controller: Controller,
    split: int,
    start: Callable[[float, np.ndarray], Any],
    rhs: Callable[[float, np.ndarray], np.ndarray],
    rtol: float,
    atol: float,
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

    The same collapse comes from the other side: an estimate that rests on its bound is left
    by round-off a few ulp *inside* it while its raw rate still pushes outward (a talos_arm
    run of the generalisation benchmark, θ̂_J 4e-18 m below its upper bound with a raw rate
    of 9e-3 m/s: BDF's steps went from 0.02 s to 1e-14 s and the solver failed). There the
    projected rate jumps from the raw rate to zero at the bound, so no implicit step exists
    and no history helps. With the state's derivative ``rhs`` (one evaluation, only after a
    short step), such an estimate within the solver's error scale ``atol + rtol·|bound|`` of
    the bound is moved onto it as well (:meth:`Controller.project_state`), and the solver
    restarted there.
    """
    head = solver.y[split:]
    rate = rhs(solver.t, solver.y)[split:]
    projected = controller.project_state(head, rate, rtol, atol)
    if projected is head or np.array_equal(projected, head):
        return solver
    state = np.array(solver.y, dtype=float)
    state[split:] = projected
    return start(solver.t, state)


def run_continuous(loop: ClosedLoop, times: np.ndarray) -> None:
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
        rhs = compiled.solver_rhs(loop.kernel, evaluations)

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
        if loop.kernel is not None and integrates_in_kernel(loop.settings):
            solver = KernelSolver(loop.kernel, horizon, loop.settings, STALL_BASE_EVALUATIONS)

            def restart(kernel_solver: KernelSolver) -> Any:
                kernel_solver.extra_evaluations += 1  # restart_on_a_bound's one rhs
                return restart_on_a_bound(
                    kernel_solver, controller, split, kernel_solver.start, rhs, rtol, atol
                )

            try:
                solver.start(0.0, x0)
                solver.run(times, states, bar, restart, started, crawl_step)
            finally:
                index = solver.index
        else:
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
                    solver = restart_on_a_bound(
                        solver, controller, split, start_solver, rhs, rtol, atol
                    )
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
            with interruptible(), progress_bar(loop.progress, index, elapsed) as recording:
                record_outputs(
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


def record_outputs(
    plant: RLEDPlant,
    controller: Controller,
    times: np.ndarray,
    states: np.ndarray,
    recorder: Recorder,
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
        compiled.record_states(kernel, controller, times, states, recorder, RECORD_BATCH, bar)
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
