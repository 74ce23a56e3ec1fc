"""One run's compiled closed loop: the kernel's functions on that run's plant and controller.

:class:`CompiledLoop` holds the kernel's ``Loop`` (built from
:func:`~rled_control.compiled.describe.describe_loop`) and calls it from Python: the
measurement, the plant's derivative, the controller's step, the closed-loop right-hand side,
the recorded outputs of a batch of states, and a stretch of samples of the sampled-data
loop. Before a run uses it, :meth:`CompiledLoop.check_against` evaluates the compiled and
the Python functions on seeded states chosen to reach every branch (inside and past the
stops, inside the barrier zones, estimates on their bounds, saturated errors), and the
controller's sampled-data update from them, and refuses the kernel when they differ:
whatever the description missed shows up there.

A loop is not thread-safe (its Pinocchio data and scratch buffers are its own): one per run.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, NamedTuple

import numpy as np

from rled_control.compiled.describe import LoopDescription, NotCompiledError
from rled_control.controllers.base import Controller
from rled_control.plant.rled_plant import Measurement, RLEDPlant

__all__ = ["CompiledLoop", "CompiledStep", "SELF_TEST_TOLERANCE"]

#: Largest difference between the compiled and the Python functions a run accepts in the
#: self-test, relative to the larger of 1 and the Python value's largest magnitude: round-off
#: (summation order, libm against NumPy) is about 1e-15 there.
SELF_TEST_TOLERANCE = 1e-10
#: Periods of the self-test's controller updates [s]: none (the discrete projection alone, of
#: the probes' estimates on and past their bounds), a 1 kHz sample, and one long enough to
#: carry interior estimates past their bounds.
ADVANCE_STEPS = (0.0, 1e-3, 10.0)


class CompiledStep(NamedTuple):
    """One compiled controller step.

    Attributes:
        voltage: armature voltages u (n,), before any voltage limit. [V]
        state_derivative: the controller state's derivative (state_size,).
        desired_current: I_d (n,). [A]
        desired_current_rate: İ_d (n,). [A/s]
    """

    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    desired_current_rate: np.ndarray


class SampledStretch(NamedTuple):
    """What :meth:`CompiledLoop.sampled` did.

    Attributes:
        sample: the next sample to compute (``status`` CONTINUE) or the sample it stopped at.
        recorded: the number of rows in the record arrays.
        status: :data:`CONTINUE`, :data:`FINISHED` (the last sample) or :data:`DIVERGED`
            (the state after that sample is out of bounds).
    """

    sample: int
    recorded: int
    status: int


#: :class:`SampledStretch` statuses (``SampledStatus`` in the C++ source).
CONTINUE, FINISHED, DIVERGED = 0, 1, 2


class CompiledLoop:
    """The kernel's closed loop of one plant and one controller.

    Args:
        module: the kernel's extension module (:func:`rled_control.compiled.build.load_kernel`).
        description: the plant and controller as the kernel reads them.

    Raises:
        NotCompiledError: the kernel refuses the description (its message says why).
    """

    def __init__(self, module: ModuleType, description: LoopDescription) -> None:
        controller = description.controller
        try:
            self._handle = module.new_loop(
                description.arm_integers,
                description.arm_floats,
                description.plant_floats,
                controller.code,
                controller.integers,
                controller.pointers,
                controller.floats,
            )
        except (ValueError, TypeError) as error:
            raise NotCompiledError(f"the kernel refused the run's description: {error}") from None
        self._module = module
        self.n, self.m, self.plant_size, self.controller_size = module.sizes(self._handle)
        self.size = self.plant_size + self.controller_size

    # ------------------------------------------------------------------ the parts
    def measure(self, q: np.ndarray) -> np.ndarray:
        """X = h(q) [m] on the task axes (Pinocchio's forward kinematics of the true arm)."""
        out = np.empty(self.m)
        self._module.measure(self._handle, np.ascontiguousarray(q, dtype=float), out)
        return out

    def plant_derivative(self, state: np.ndarray, voltage: np.ndarray) -> np.ndarray:
        """The plant's derivative (3n,) at ``state`` under ``voltage`` (as applied)."""
        out = np.empty(self.plant_size)
        self._module.plant_derivative(
            self._handle,
            np.ascontiguousarray(state, dtype=float),
            np.ascontiguousarray(voltage, dtype=float),
            out,
        )
        return out

    def step(self, measurement: Measurement, state: np.ndarray) -> CompiledStep:
        """The controller's step on ``measurement`` and its ``state`` (fresh arrays)."""
        n = self.n
        out = CompiledStep(np.empty(n), np.empty(self.controller_size), np.empty(n), np.empty(n))
        self._module.controller_step(
            self._handle,
            *(np.ascontiguousarray(value, dtype=float) for value in measurement),
            np.ascontiguousarray(state, dtype=float),
            *out,
        )
        return out

    def advance(self, state: np.ndarray, state_derivative: np.ndarray, dt: float) -> np.ndarray:
        """The digital controller's update Π(ξ + Δt ξ̇) (a new array; ``Controller.advance``)."""
        out = np.array(state, dtype=float)
        self._module.controller_advance(
            self._handle, out, np.ascontiguousarray(state_derivative, dtype=float), float(dt)
        )
        return out

    def step_seconds(self, measurement: Measurement, state: np.ndarray, count: int) -> float:
        """The time [s] of one controller step, timed inside the kernel over ``count`` steps."""
        seconds: float = self._module.time_step(
            self._handle,
            *(np.ascontiguousarray(value, dtype=float) for value in measurement),
            np.ascontiguousarray(state, dtype=float),
            int(count),
        )
        return seconds

    # ------------------------------------------------------------------ the loop
    @property
    def module(self) -> ModuleType:
        """The kernel's extension module."""
        return self._module

    def new_integrator(self, horizon: float, rtol: float, atol: float, max_step: float) -> Any:
        """The kernel's BDF integrator on this loop, to ``horizon`` (an opaque handle).

        :class:`rled_control.compiled.integrate.KernelSolver` drives it.
        """
        return self._module.new_integrator(
            self._handle, float(horizon), float(rtol), float(atol), float(max_step)
        )

    def rhs(self, t: float, x: np.ndarray, out: np.ndarray) -> bool:
        """The closed loop's derivative at ``x`` into ``out``; False when it is not finite."""
        finite: bool = self._module.rhs(self._handle, t, x, out)
        return finite

    def outputs(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X, I_d and the applied u of each closed-loop state (N, size) (N rows each)."""
        rows = states.shape[0]
        X = np.empty((rows, self.m))  # noqa: N806 (paper symbol)
        desired = np.empty((rows, self.n))
        voltage = np.empty((rows, self.n))
        self._module.outputs(self._handle, np.ascontiguousarray(states), X, desired, voltage)
        return X, desired, voltage

    def sampled(
        self,
        xp: np.ndarray,
        xc: np.ndarray,
        first: int,
        last: int,
        *,
        count: int,
        period: float,
        horizon: float,
        substeps: int,
        stride: int,
        noise: np.ndarray | None,
        position_std: float,
        velocity_std: float,
        max_state: float,
        max_joint_velocity: float,
        records: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        recorded: int,
    ) -> SampledStretch:
        """Samples ``first``..``last`` of the sampled-data loop; ``xp``, ``xc`` in place.

        ``records`` are the arrays of times, states, X, I_d and u that rows ``recorded``
        onwards are written into; ``noise`` is ``None`` or one row of m + n standard normal
        draws per sample (X's first, then q̇'s), as the Python loop draws them.
        """
        sample, rows, status = self._module.sampled(
            self._handle,
            xp,
            xc,
            int(first),
            int(last),
            int(count),
            float(period),
            float(horizon),
            int(substeps),
            int(stride),
            noise,
            float(position_std),
            float(velocity_std),
            float(max_state),
            float(max_joint_velocity),
            *records,
            int(recorded),
        )
        return SampledStretch(int(sample), int(rows), int(status))

    # ------------------------------------------------------------------ the self-test
    def check_against(self, plant: RLEDPlant, controller: Controller, seed: int = 0) -> float:
        """Compare the compiled measurement, plant and controller with the Python ones.

        On seeded states: inside the joint ranges, past the stops, in the barrier zones, with
        the estimates on their bounds and the error saturated; with a reference path, each
        of them also with the clock τ inside the path and past T* (:func:`_clock_probes`);
        and the sampled-data update (``Controller.advance``, with its discrete projection)
        from each.

        Returns:
            The largest relative difference found (:data:`SELF_TEST_TOLERANCE` at most).

        Raises:
            NotCompiledError: a difference above :data:`SELF_TEST_TOLERANCE` (the part and
                its size in the message).
        """
        worst = 0.0
        for case, (xp, xc, voltage, X) in enumerate(_probe_states(plant, controller, seed)):
            n = self.n
            q, qd, current = xp[:n], xp[n : 2 * n], xp[2 * n :]
            worst = _compare("measurement", case, self.measure(q), plant.measure(xp).X, worst)
            worst = _compare(
                "plant derivative",
                case,
                self.plant_derivative(xp, voltage),
                plant.derivative(0.0, xp, voltage),
                worst,
            )
            measurement = Measurement(X, q, qd, current)
            expected: Any = controller.step(measurement, xc)
            got = self.step(measurement, xc)
            for name in ("voltage", "state_derivative", "desired_current"):
                worst = _compare(
                    f"controller {name}", case, getattr(got, name), getattr(expected, name), worst
                )
            for dt in ADVANCE_STEPS:  # the sampled update, past the bounds for the long step
                worst = _compare(
                    f"controller update (dt = {dt:g} s)",
                    case,
                    self.advance(xc, expected.state_derivative, dt),
                    controller.advance(xc, expected.state_derivative, dt),
                    worst,
                )
        return worst


def _compare(part: str, case: int, got: np.ndarray, expected: Any, worst: float) -> float:
    reference = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(reference), initial=0.0)))
    with np.errstate(invalid="ignore"):
        difference = float(np.max(np.abs(got - reference), initial=0.0)) / scale
    if not difference <= SELF_TEST_TOLERANCE:
        raise NotCompiledError(
            f"the compiled {part} differs from the Python one by {difference:.3g} (relative, "
            f"probe {case}); the kernel does not implement what this run computes"
        )
    return max(worst, difference)


def _probe_states(
    plant: RLEDPlant, controller: Controller, seed: int
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Seeded (plant state, controller state, voltage, X) that reach every branch.

    X is the controller's measurement: the target plus an error of 5 mm to 0.3 m (inside
    and beyond a saturation's knee).
    """
    rng = np.random.default_rng(seed)
    n = plant.n
    arm = plant.arm
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    state0 = np.asarray(controller.initial_state(), dtype=float)
    target = np.asarray(controller.target, dtype=float)
    info = {item.name: item for item in controller.estimate_info}
    slices = _estimate_slices(controller)
    probes = []
    for case in range(4):
        span = upper - lower
        if case == 0:  # inside the ranges and away from the barrier zones
            q = lower + span * rng.uniform(0.4, 0.6, n)
        elif case == 1:  # in the barrier zones, near a limit
            q = np.where(rng.uniform(size=n) < 0.5, lower + 0.02 * span, upper - 0.02 * span)
        else:  # past the stops (both sides), with a velocity into the stop for some
            q = np.where(rng.uniform(size=n) < 0.5, lower - 0.01, upper + 0.01)
        qd = rng.normal(0.0, 1.0, n)
        current = rng.normal(0.0, 1.0, n)
        xc = state0 + 0.01 * rng.normal(size=state0.size) * (1.0 + np.abs(state0))
        for name, where in slices.items():  # estimates on (and past) their bounds
            item = info[name]
            if case >= 2 and item.lower is not None:
                low = np.asarray(item.lower, dtype=float)
                high = np.asarray(item.upper if item.upper is not None else [np.inf] * item.size)
                pick = np.where(rng.uniform(size=item.size) < 0.5, low, high)
                pick = np.where(np.isfinite(pick), pick, xc[where])
                if case == 3:
                    pick = pick + np.where(pick == low, -1e-3, 1e-3)
                xc[where] = pick
        error = rng.normal(0.0, (0.005, 0.03, 0.3, 0.02)[case], target.size)
        probes.append(
            (np.concatenate((q, qd, current)), xc, rng.normal(0.0, 5.0, n), target + error)
        )
    return probes + _clock_probes(controller, probes, rng)


def _clock_probes(
    controller: Controller,
    probes: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """With a reference path, each probe again with its clock τ inside the path and past T*.

    The probes above leave τ near 0 (the initial state, perturbed); these put it at a time
    inside (0.05 T*, 0.95 T*) (the moving set-point, its feed-forward and null-space term)
    and at T* (1 + U(0.01, 1)) (the path at rest at its goal: the paper's law), so that the
    check covers the whole path. ``[]`` without a path.
    """
    law = getattr(controller, "desired_current_law", None)
    path = getattr(law, "reference_path", None)
    clock = getattr(getattr(law, "slices", None), "tau", None)
    if path is None or clock is None:
        return []
    end = float(path.trajectory.end_time)
    more = []
    for xp, xc, voltage, X in probes:
        for tau in (end * rng.uniform(0.05, 0.95), end * (1.0 + rng.uniform(0.01, 1.0))):
            moved = xc.copy()
            moved[clock] = tau
            more.append((xp, moved, voltage, X))
    return more


def _estimate_slices(controller: Controller) -> dict[str, slice]:
    """Where each bounded estimate lies in the controller state (by the state's own split)."""
    state = np.arange(controller.state_size, dtype=float)
    blocks = controller.unpack_state(state)
    slices = {}
    for item in controller.estimate_info:
        if not item.bounded or not hasattr(blocks, item.name):
            continue
        positions = np.asarray(getattr(blocks, item.name), dtype=float).astype(int)
        if positions.size and np.all(np.diff(positions) == 1):
            slices[item.name] = slice(int(positions[0]), int(positions[-1]) + 1)
    return slices
