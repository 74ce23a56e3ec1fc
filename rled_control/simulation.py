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
    :class:`~rled_control.camera.Camera` with its own rate, latency and jitter (the
    controller holds, or predicts forward, the newest delivered frame).

Divergence (a non-finite state, a state entry beyond ``max_state``, or a joint velocity
beyond ``max_joint_velocity``) raises :class:`~rled_control.errors.SimulationDivergedError`
carrying the time, the state and the partial :class:`SimulationResult`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import integrate
from tqdm import tqdm

from rled_control.camera import Camera, CameraSchedule
from rled_control.controllers.base import Controller
from rled_control.errors import InvalidParameterError, SimulationDivergedError
from rled_control.plant import Measurement, RLEDPlant
from rled_control.result import SimulationResult

__all__ = ["MeasurementNoise", "run_closed_loop", "SOLVERS", "MODES"]

#: ODE methods accepted in continuous mode
SOLVERS: dict[str, type[integrate.OdeSolver]] = {
    "LSODA": integrate.LSODA,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "RK45": integrate.RK45,
    "RK23": integrate.RK23,
    "DOP853": integrate.DOP853,
}

#: simulation modes
MODES = ("continuous", "sampled")

#: wall time [s] after which an automatic progress bar appears
PROGRESS_DELAY = 2.0

_ESTIMATE_FIELDS = ("theta_J", "theta_K", "theta_L", "theta_R", "theta_KE", "theta_KN_prime")


@dataclass(frozen=True)
class MeasurementNoise:
    """Gaussian measurement noise of a sampled-data controller (seeded, reproducible).

    Attributes:
        position_std: standard deviation of the noise on each task coordinate of X. [m]
        velocity_std: standard deviation of the noise on each joint velocity q̇. [rad/s]
        seed: seed of the noise generator (``numpy.random.default_rng``).
    """

    position_std: float = 0.0  # [m]
    velocity_std: float = 0.0  # [rad/s]
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("position_std", "velocity_std"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(name, getattr(self, name), "must be >= 0, finite")
            object.__setattr__(self, name, value)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise InvalidParameterError("seed", self.seed, "must be an integer")


class _Diverged(Exception):
    """Internal: raised from inside the ODE right-hand side."""

    def __init__(self, t: float, state: np.ndarray, reason: str) -> None:
        self.t = t
        self.state = state
        self.reason = reason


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
        self.final_controller_state: np.ndarray | None = None  # the state at the last sample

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
        target: np.ndarray,
        parameter_names: tuple[str, ...],
        joint_names: tuple[str, ...],
        task_axes: str,
        metadata: dict[str, Any],
        truncated: bool,
    ) -> SimulationResult:
        k = self.count
        series = {name: getattr(self, name)[:k] for name in ("t", "q", "qd", "I", "I_d", "u")}
        n = self.q.shape[1]
        estimates = {
            name: self.blocks[name][:k] if name in self.blocks else np.zeros((k, n))
            for name in _ESTIMATE_FIELDS
        }
        return SimulationResult(
            X=self.X[:k],
            e=self.X[:k] - target,
            X_d=target,
            parameter_names=parameter_names,
            joint_names=joint_names,
            task_axes=task_axes,
            metadata=metadata,
            truncated=truncated,
            **series,
            **estimates,
        )


def _output_times(horizon: float, rate: float) -> np.ndarray:
    count = int(math.floor(horizon * rate + 1e-9))
    times = np.arange(count + 1) / rate
    if horizon - times[-1] > 1e-12 * max(1.0, horizon):
        times = np.append(times, horizon)
    return times


def _positive(name: str, value: float) -> float:
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise InvalidParameterError(name, value, "must be positive (> 0) and finite")
    return number


def _arm_metadata(plant: RLEDPlant) -> dict[str, Any]:
    """What a viewer or a replay needs to rebuild the arm (JSON-able)."""
    arm = plant.arm
    actuators = plant.actuators
    info: dict[str, Any] = {
        "urdf_path": str(getattr(arm, "urdf_path", "")),
        "tip": getattr(arm, "tip", None),
        "task_axes": getattr(arm, "task_axes", None),
        "package_dirs": [str(p) for p in getattr(arm, "package_dirs", ())],
        "locked_joints": dict(getattr(arm, "locked_joints", {})),
        "gravity": np.asarray(getattr(arm, "gravity", np.zeros(3))).tolist(),
        "actuators": {
            "inductance": actuators.inductance.tolist(),
            "resistance": actuators.resistance.tolist(),
            "back_emf": actuators.back_emf.tolist(),
            "torque_constant": actuators.torque_constant.tolist(),
            "voltage_limit": None
            if actuators.voltage_limit is None
            else actuators.voltage_limit.tolist(),
        },
        "damping": np.asarray(plant.damping).tolist(),
    }
    return info


def _controller_metadata(controller: Controller) -> dict[str, Any]:
    info: dict[str, Any] = {"controller": type(controller).__name__}
    for name in ("gains", "initial_estimates", "bounds", "saturation"):
        value = getattr(controller, name, None)
        if value is not None and hasattr(value, "to_dict"):
            info[name] = value.to_dict()
    bounds = getattr(controller, "bounds", None)
    if bounds is not None:
        info["theta_J_min"] = np.asarray(bounds.theta_J_min).tolist()
        info["theta_J_max"] = np.asarray(bounds.theta_J_max).tolist()
        info["theta_K_min"] = float(bounds.theta_K_min)
    if hasattr(controller, "adapt"):
        info["adapt"] = bool(controller.adapt)
    return info


def run_closed_loop(
    plant: RLEDPlant,
    controller: Controller,
    q0: ArrayLike,
    horizon: float,
    *,
    mode: str = "continuous",
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    sample_rate: float = 1000.0,
    output_rate: float = 1000.0,
    noise: MeasurementNoise | None = None,
    camera: Camera | None = None,
    progress: bool | None = None,
    metadata: dict[str, Any] | None = None,
    qd0: ArrayLike | None = None,
    I0: ArrayLike | None = None,  # noqa: N803 (paper symbol)
    controller_state0: ArrayLike | None = None,
    substeps: int = 1,
    max_step: float = math.inf,
    max_state: float = 1e6,
    max_joint_velocity: float = 1e3,
) -> SimulationResult:
    """Simulate the closed loop of ``plant`` and ``controller`` for ``horizon`` seconds.

    The run starts from rest at q0 (DESIGN A9: q̇ = 0, I = 0) with the controller at its
    initial state, unless ``qd0``, ``I0`` and ``controller_state0`` say otherwise: a run
    continues another from its last sample with ``q0, qd0, I0 = result.q[-1],
    result.qd[-1], result.I[-1]`` and ``controller_state0 =
    result.metadata["final_controller_state"]`` (:mod:`rled_control.setpoints` does so).

    Args:
        plant: the true RLED plant.
        controller: the controller (sees only ``plant.measure`` and its own state).
        q0: initial joint positions (n,). [rad] or [m]
        horizon: simulated duration (> 0). [s]
        mode: ``"continuous"`` (one ODE) or ``"sampled"`` (digital controller, ZOH).
        method: ODE method in continuous mode, one of :data:`SOLVERS`.
        rtol: relative tolerance of the ODE solver (continuous mode).
        atol: absolute tolerance of the ODE solver (continuous mode).
        sample_rate: controller rate in sampled mode. [Hz]
        output_rate: rate of the recorded samples (sampled mode: rounded to a whole number
            of controller samples). [Hz]
        noise: measurement noise on X and q̇ (sampled mode only). With a camera, a frame
            carries the noise drawn at its exposure sample.
        camera: the camera that measures X (sampled mode only; default: X at every control
            sample, without delay). Its settings and the frames it delivered (exposure and
            arrival times, the X they showed) are recorded in ``metadata["camera"]``.
        progress: show a tqdm bar: None = only once the run has taken more than
            :data:`PROGRESS_DELAY` s of wall time, True = always, False = never.
        metadata: extra JSON-able metadata stored in the result (e.g. ``scenario_yaml``);
            its keys override the automatic ones.
        qd0: initial joint velocities (default zero). [rad/s]
        I0: initial currents (default zero). [A]
        controller_state0: initial controller state (state_size,) (default
            ``controller.initial_state()``).
        substeps: RK4 steps of the plant per controller sample (sampled mode, >= 1).
        max_step: largest ODE step (continuous mode). [s]
        max_state: divergence bound on |state entries|.
        max_joint_velocity: divergence bound on |q̇|. [rad/s]

    Returns:
        The :class:`SimulationResult` (true X, q, q̇, I; controller I_d, applied u, estimates)
        with metadata: arm description, bounds, settings, ``wall_time``, and
        ``final_controller_state`` (the controller state at the last sample, a list).

    Raises:
        InvalidParameterError: unknown mode or method, bad rates, tolerances, horizon or q0
            shape, a controller_state0 of the wrong shape or not finite, noise or a camera
            in continuous mode, a camera faster than the control
            rate, or a predicting camera with a controller that has no believed kinematics.
        SimulationDivergedError: the loop diverged; ``.result`` holds the record up to then
            (``truncated=True``).
    """
    if mode not in MODES:
        raise InvalidParameterError("mode", mode, f"must be one of {list(MODES)}")
    if mode == "continuous" and method not in SOLVERS:
        raise InvalidParameterError("method", method, f"must be one of {list(SOLVERS)}")
    horizon = _positive("horizon", horizon)
    output_rate = _positive("output_rate", output_rate)
    sample_rate = _positive("sample_rate", sample_rate)
    rtol = _positive("rtol", rtol)
    atol = _positive("atol", atol)
    max_state = _positive("max_state", max_state)
    max_joint_velocity = _positive("max_joint_velocity", max_joint_velocity)
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise InvalidParameterError("substeps", substeps, "must be an integer >= 1")
    if noise is not None and mode != "sampled":
        raise InvalidParameterError(
            "noise",
            noise,
            "measurement noise needs mode='sampled' (a continuous-time ODE "
            "right-hand side must be deterministic)",
        )
    if camera is not None and not isinstance(camera, Camera):
        raise InvalidParameterError("camera", camera, "must be a rled_control.camera.Camera")
    if camera is not None and mode != "sampled":
        raise InvalidParameterError(
            "camera", camera, "a camera needs mode='sampled' (frames arrive at sample instants)"
        )
    if camera is not None and camera.predict and not hasattr(controller, "believed_velocity"):
        raise InvalidParameterError(
            "camera",
            camera,
            f"predict=True needs a controller with believed kinematics (believed_velocity); "
            f"{type(controller).__name__} has none",
        )

    n = plant.n
    zeros = np.zeros(n)
    plant_state0 = plant.pack_state(q0, zeros if qd0 is None else qd0, zeros if I0 is None else I0)
    if controller_state0 is None:
        controller_state0 = np.asarray(controller.initial_state(), dtype=float)
    else:
        given = np.array(controller_state0, dtype=float)
        if given.shape != (controller.state_size,) or not np.all(np.isfinite(given)):
            raise InvalidParameterError(
                "controller_state0",
                controller_state0,
                f"must be {controller.state_size} finite values (the controller state)",
            )
        controller_state0 = given
    target = np.asarray(getattr(controller, "target", np.zeros(plant.m)), dtype=float)
    blocks = {
        name: np.asarray(value).size
        for name, value in controller.unpack_state(controller_state0)._asdict().items()
        if name in _ESTIMATE_FIELDS
    }
    arm = plant.arm
    parameter_names = tuple(getattr(controller, "parameter_names", ()))
    joint_names = tuple(arm.joint_names)
    task_axes = str(arm.task_axes)

    info: dict[str, Any] = _arm_metadata(plant)
    info.update(_controller_metadata(controller))
    info.update(
        {
            "target": target.tolist(),
            "q0": np.asarray(q0, dtype=float).tolist(),
            "horizon": horizon,
            "mode": mode,
            "noise": None if noise is None else asdict(noise),
            "camera": None if camera is None else camera.to_dict(),
        }
    )
    stride = 1
    if mode == "continuous":
        info.update({"method": method, "rtol": rtol, "atol": atol, "max_step": max_step})
    else:
        stride = max(1, int(round(sample_rate / output_rate)))
        output_rate = sample_rate / stride
        info.update({"sample_rate": sample_rate, "substeps": int(substeps)})
    info["output_rate"] = output_rate
    if metadata:
        info.update(metadata)

    times = _output_times(horizon, output_rate)
    recorder = _Recorder(times.size + 1, n, plant.m, blocks)
    frames = None
    if camera is not None:
        frames = _CameraFrames(camera, sample_rate, _sample_count(horizon, sample_rate), plant.m)
    clock = time.perf_counter()

    def finish(truncated: bool, extra: dict[str, Any] | None = None) -> SimulationResult:
        meta = dict(info)
        meta["wall_time"] = time.perf_counter() - clock
        if frames is not None:
            meta["camera"] = frames.record(meta.get("camera"))
        final_state = recorder.final_controller_state
        meta["final_controller_state"] = None if final_state is None else final_state.tolist()
        if extra:
            meta.update(extra)
        return recorder.result(target, parameter_names, joint_names, task_axes, meta, truncated)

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
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if mode == "continuous":
                _run_continuous(
                    plant,
                    controller,
                    plant_state0,
                    controller_state0,
                    horizon,
                    times,
                    recorder,
                    target,
                    bar,
                    method,
                    rtol,
                    atol,
                    max_step,
                    max_state,
                    max_joint_velocity,
                )
            else:
                _run_sampled(
                    plant,
                    controller,
                    plant_state0,
                    controller_state0,
                    horizon,
                    stride,
                    recorder,
                    target,
                    bar,
                    sample_rate,
                    int(substeps),
                    noise,
                    frames,
                    max_state,
                    max_joint_velocity,
                )
    except _Diverged as diverged:
        partial = finish(True, {"divergence": {"time": diverged.t, "reason": diverged.reason}})
        raise SimulationDivergedError(
            diverged.t, diverged.state, diverged.reason, result=partial
        ) from None
    finally:
        bar.close()
    return finish(False)


def _check(
    t: float, state: np.ndarray, n: int, max_state: float, max_joint_velocity: float
) -> None:
    peak = float(np.max(np.abs(state)))
    if not math.isfinite(peak):
        raise _Diverged(t, state.copy(), "non-finite state")
    if peak > max_state:
        raise _Diverged(t, state.copy(), f"|state| = {peak:.3g} exceeds max_state = {max_state:g}")
    velocity = float(np.max(np.abs(state[n : 2 * n])))
    if velocity > max_joint_velocity:
        raise _Diverged(
            t,
            state.copy(),
            f"|qd| = {velocity:.3g} rad/s exceeds max_joint_velocity = {max_joint_velocity:g}",
        )


def _run_continuous(
    plant: RLEDPlant,
    controller: Controller,
    plant_state0: np.ndarray,
    controller_state0: np.ndarray,
    horizon: float,
    times: np.ndarray,
    recorder: _Recorder,
    target: np.ndarray,
    bar: Any,
    method: str,
    rtol: float,
    atol: float,
    max_step: float,
    max_state: float,
    max_joint_velocity: float,
) -> None:
    """Integrate the closed loop as one ODE; record states at ``times`` from dense output.

    The controller outputs (I_d, u) of the recorded states are computed afterwards in one
    batch (:meth:`Controller.evaluate_many`), also when the run diverges.
    """
    n = plant.n
    split = plant.state_size
    size = split + controller_state0.size
    measure = plant.measure
    plant_derivative = plant.derivative
    step = controller.step
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        xp = x[:split]
        out = step(measure(xp), x[split:])
        dx = np.empty(size)
        dx[:split] = plant_derivative(t, xp, out.voltage if clip is None else clip(out.voltage))
        dx[split:] = out.state_derivative
        if not math.isfinite(float(dx.sum())):
            raise _Diverged(t, x.copy(), "non-finite state derivative")
        return dx

    states = np.empty((times.size, size))
    x0 = np.concatenate((plant_state0, controller_state0))
    states[0] = x0
    index = 1
    try:
        _check(0.0, x0, n, max_state, max_joint_velocity)
        solver = SOLVERS[method](rhs, 0.0, x0, horizon, rtol=rtol, atol=atol, max_step=max_step)
        shown = 0.0
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                raise _Diverged(
                    solver.t, np.asarray(solver.y).copy(), f"ODE solver failed: {message}"
                )
            _check(solver.t, solver.y, n, max_state, max_joint_velocity)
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
        states[index:] = solver.y  # the solver stopped at t_bound = horizon
        index = times.size
    finally:
        _record_states(plant, controller, times[:index], states[:index], recorder, target)


def _record_states(
    plant: RLEDPlant,
    controller: Controller,
    times: np.ndarray,
    states: np.ndarray,
    recorder: _Recorder,
    target: np.ndarray,
) -> None:
    """Measure the recorded closed-loop states and evaluate the controller on all of them."""
    if times.size == 0:
        return
    split = plant.state_size
    measured = [plant.measure(x) for x in states[:, :split]]
    batch = Measurement(*(np.array(values) for values in zip(*measured, strict=True)))
    controller_states = states[:, split:]
    output = controller.evaluate_many(batch.X, batch.q, batch.qd, batch.I, controller_states)
    limit = plant.actuators.voltage_limit
    voltage = np.asarray(output.voltage, dtype=float)
    if limit is not None:  # the batch form of Actuators.clip_voltage
        voltage = np.clip(voltage, -limit, limit)
    estimates = controller.estimates_many(controller_states)
    recorder.add_many(times, batch, output.desired_current, voltage, estimates)
    recorder.final_controller_state = np.array(controller_states[-1])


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


def _sample_count(horizon: float, sample_rate: float) -> int:
    """Index of the last control sample of a sampled-data run (samples 0 … count)."""
    return int(math.ceil(horizon * sample_rate - 1e-9))


class _CameraFrames:
    """The camera's precomputed schedule and the frames it captured during a run."""

    def __init__(self, camera: Camera, sample_rate: float, count: int, m: int) -> None:
        self.camera = camera
        self.schedule: CameraSchedule = camera.schedule(sample_rate, count)
        self.images = np.full((self.schedule.frame_count, m), np.nan)  # X of each frame [m]
        self.captured = 0

    def record(self, settings: Any) -> dict[str, Any]:
        """Metadata: the settings and the frames captured (times [s] and X [m])."""
        done = self.captured
        return {
            **(settings if isinstance(settings, dict) else self.camera.to_dict()),
            "frame_count": done,
            "exposure_times": self.schedule.exposure_times[:done].tolist(),
            "arrival_times": self.schedule.arrival_times[:done].tolist(),
            "frame_X": self.images[:done].tolist(),
        }


def _run_sampled(
    plant: RLEDPlant,
    controller: Controller,
    plant_state0: np.ndarray,
    controller_state0: np.ndarray,
    horizon: float,
    stride: int,
    recorder: _Recorder,
    target: np.ndarray,
    bar: Any,
    sample_rate: float,
    substeps: int,
    noise: MeasurementNoise | None,
    frames: _CameraFrames | None,
    max_state: float,
    max_joint_velocity: float,
) -> None:
    """Digital controller with zero-order hold; the plant by fixed-step RK4 between samples.

    With a camera, X is looked up in its precomputed schedule: the frame exposed at this
    sample (if any) is captured, and the newest delivered frame is held (or predicted).
    """
    n = plant.n
    split = plant.state_size
    measure = plant.measure
    plant_derivative = plant.derivative
    step = controller.step
    advance = controller.advance
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage
    period = 1.0 / sample_rate
    count = _sample_count(horizon, sample_rate)
    rng = None if noise is None else np.random.default_rng(noise.seed)
    if frames is not None:  # lookups of the precomputed camera schedule
        exposed_frame = frames.schedule.exposed_frame
        held_frame = frames.schedule.held_frame
        age = frames.schedule.age
        images = frames.images
        believed_velocity = getattr(controller, "believed_velocity", None)
        predict = frames.camera.predict
    progress_every = max(1, count // 100)
    screen = min(max_state, max_joint_velocity) ** 2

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
            if frames is not None:
                frame = exposed_frame[k]
                if frame >= 0:
                    images[frame] = seen.X
                    frames.captured = frame + 1
                X_seen = images[held_frame[k]]
                if predict and believed_velocity is not None:  # X̂ = X_frame + Ĵ q̇ · age
                    X_seen = X_seen + age[k] * believed_velocity(seen.q, seen.qd, xc)
                seen = Measurement(X_seen, seen.q, seen.qd, seen.I)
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
    finally:
        plant_states = record_x[:recorded, :split]
        measurements = Measurement(
            record_X[:recorded],
            plant_states[:, :n],
            plant_states[:, n : 2 * n],
            plant_states[:, 2 * n :],
        )
        recorder.add_many(
            record_t[:recorded],
            measurements,
            record_I_d[:recorded],
            record_u[:recorded],
            controller.estimates_many(record_x[:recorded, split:]),
        )
        if recorded:
            recorder.final_controller_state = record_x[recorded - 1, split:].copy()
