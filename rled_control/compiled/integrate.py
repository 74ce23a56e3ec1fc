"""The continuous mode integrated inside the kernel: :class:`KernelSolver`.

The kernel's integrator (``kernel/bdf.hpp``) is SciPy's BDF ported to C++ (the variable-order
NDF/BDF of orders 1 to 5, its finite-difference Jacobian reused across steps, its initial
step), on the kernel's right-hand side; ``kernel/continuous.hpp`` runs its steps between
output samples with, after each step, the checks of
:func:`rled_control.simulation.continuous.run_continuous` in the same order (state bounds,
evaluation budget, wall-time budget, dense output, crawl). It stands for the stiff methods
:data:`~rled_control.integration.settings.KERNEL_METHODS` (BDF, Radau, LSODA) at the run's
``rtol``, ``atol`` and ``max_step``: the same error norm and tolerances, another step sequence
than Radau's or LSODA's, so the trajectories agree at the tolerance, not to the bit
(``tests/test_compiled_integrator.py``; docs/DESIGN.md section 10).

:meth:`KernelSolver.run` calls the kernel stretch by stretch: a stretch ends at the next 1 %
of the horizon (the progress bar; not when the bar is disabled, ``progress=False``) or after
:data:`MAX_STEPS` steps, so that a KeyboardInterrupt arrives between stretches, as in the
sampled mode's :func:`rled_control.compiled.drive.run_sampled`.
A step shorter than the crawl threshold returns to Python, which asks
:func:`~rled_control.simulation.continuous.restart_on_a_bound` (through ``restart``) whether
to restart from the projected state. The stops are the Python loop's: ``Diverged`` with the
same reasons at the same time and state, ``Stalled`` with the same messages.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rled_control.compiled.loop import CompiledLoop
from rled_control.integration.early_stop import Diverged, Stalled, check_state
from rled_control.integration.settings import KERNEL_METHODS, SimulationSettings

__all__ = ["MAX_STEPS", "KernelSolver", "integrates_in_kernel"]

#: Most steps the kernel takes between two returns to Python (an interrupt's latency: a step
#: of the Panda's loop is 10-100 µs).
MAX_STEPS = 256
#: SciPy BDF's message when the step size falls below the spacing of the numbers at t.
TOO_SMALL_STEP = "Required step size is less than spacing between numbers."
#: The kernel's stretch statuses (IntegratorStatus in kernel/continuous.hpp).
STRETCH_DONE, HORIZON, NON_FINITE, STEP_FAILED, OUT_OF_BOUNDS = 0, 1, 2, 3, 4
OVER_BUDGET, OVER_WALL, CRAWLING = 5, 6, 7


def integrates_in_kernel(settings: SimulationSettings) -> bool:
    """Whether a compiled run of ``settings`` integrates in the kernel (else with SciPy).

    In continuous mode with ``integrator`` ``"compiled"``, or ``"auto"`` and a method of
    :data:`~rled_control.integration.settings.KERNEL_METHODS`.
    """
    if settings.mode != "continuous" or settings.integrator == "scipy":
        return False
    return settings.method in KERNEL_METHODS


class KernelSolver:
    """One run's continuous-time integration in the kernel.

    Attributes (after :meth:`run`, also when it raised): ``index`` the output rows written,
    ``t`` and ``y`` the solver's time and state.

    Args:
        loop: the run's compiled loop.
        horizon: the end time. [s]
        settings: the run's settings (``rtol``, ``atol``, ``max_step``, the bounds and budgets).
        base_evaluations: the evaluations a run may use before the per-second budget applies.
    """

    def __init__(
        self,
        loop: CompiledLoop,
        horizon: float,
        settings: SimulationSettings,
        base_evaluations: float,
    ) -> None:
        self._loop = loop
        self._module = loop.module
        self._handle = loop.new_integrator(horizon, settings.rtol, settings.atol, settings.max_step)
        self.horizon = float(horizon)
        self.settings = settings
        self.base_evaluations = float(base_evaluations)
        self.index = 0
        self.t = 0.0
        self.y = np.zeros(loop.size)
        self.extra_evaluations = 0  # the right-hand sides evaluated from Python (restarts)

    def state(self) -> tuple[float, float, int, int, int, int]:
        """(t, last step size, evaluations, steps, Jacobians, LU factorizations); y updated."""
        y = np.empty(self._loop.size)
        t, step, evaluations, steps, jacobians, lus = self._module.integrator_state(self._handle, y)
        self.t, self.y = float(t), y
        return self.t, float(step), int(evaluations) + self.extra_evaluations, steps, jacobians, lus

    def start(self, t0: float, state: np.ndarray) -> KernelSolver:
        """Start (or restart, without history) from ``(t0, state)``; this solver.

        Raises:
            Diverged: a derivative at the start (or its initial-step probe) is not finite.
        """
        if not self._module.start_integrator(
            self._handle, float(t0), np.ascontiguousarray(state, dtype=float)
        ):
            self._raise_non_finite()
        self.state()
        return self

    def _raise_non_finite(self) -> None:
        x = np.empty(self._loop.size)
        t = self._module.integrator_failure(self._handle, x)
        raise Diverged(float(t), x, "non-finite state derivative")

    def run(
        self,
        times: np.ndarray,
        states: np.ndarray,
        bar: Any,
        restart: Callable[[KernelSolver], KernelSolver],
        started: float,
        crawl_step: float,
    ) -> None:
        """Integrate to the horizon, writing ``states[index:]`` at ``times`` (row 0 is set).

        Args:
            times: the output times (row 0 at the start).
            states: the output rows, ``(times.size, size)``.
            bar: the progress bar (``update`` by simulated seconds).
            restart: called after a step shorter than ``crawl_step``; returns this solver,
                restarted or not (:func:`~rled_control.simulation.continuous.restart_on_a_bound`).
            started: ``time.perf_counter()`` at the run's start (the wall-time budget).
            crawl_step: the step length below which ``restart`` is asked. [s]

        Raises:
            Diverged: a non-finite derivative, a failed step or a state out of bounds.
            Stalled: the evaluation or wall-time budget exceeded.
        """
        settings, horizon = self.settings, self.horizon
        wall_limit = settings.max_wall_time
        per_second = settings.max_evaluations_per_second
        self.index = 1
        shown = 0.0
        # a hidden bar (progress=False) needs no stop at each 1 %: stretches of MAX_STEPS steps
        progress_step = horizon if getattr(bar, "disable", False) else 0.01 * horizon
        while True:
            next_progress = min(horizon, shown + progress_step)
            remaining = -1.0
            if wall_limit is not None:
                remaining = max(0.0, wall_limit - (time.perf_counter() - started))
            status, index = self._module.advance_integrator(
                self._handle,
                times,
                states,
                self.index,
                next_progress,
                MAX_STEPS,
                settings.max_state,
                settings.max_joint_velocity,
                self.base_evaluations - self.extra_evaluations,
                per_second,
                remaining,
                float(crawl_step),
            )
            self.index = int(index)
            t, step, evaluations, *_ = self.state()
            if status == NON_FINITE:
                self._raise_non_finite()
            if status == STEP_FAILED:
                raise Diverged(t, self.y.copy(), f"ODE solver failed: {TOO_SMALL_STEP}")
            if status == OUT_OF_BOUNDS:
                check_state(
                    t, self.y, self._loop.n, settings.max_state, settings.max_joint_velocity
                )
                raise Diverged(t, self.y.copy(), "state out of bounds")  # pragma: no cover
            if status == OVER_BUDGET:
                raise Stalled(
                    t,
                    self.y.copy(),
                    f"{evaluations} right-hand-side evaluations for {t:.4g} s simulated "
                    f"(budget {self.base_evaluations:.0f} + {per_second:g}/s; last step "
                    f"{step:.3g} s)",
                )
            if status == OVER_WALL or (
                wall_limit is not None and time.perf_counter() - started > wall_limit
            ):
                raise Stalled(t, self.y.copy(), f"wall time above max_wall_time = {wall_limit:g} s")
            if t - shown >= 0.01 * horizon or status == HORIZON:
                bar.update(t - shown)
                shown = t
            if status == HORIZON:
                return
            if status == CRAWLING:
                restart(self)
