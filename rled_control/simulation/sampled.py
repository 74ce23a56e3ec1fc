"""The sampled-data mode: a digital controller with zero-order hold, the plant by RK4 between.

At each sample the controller measures (optionally with noise), computes the voltage, holds it
(zero-order hold) and advances its own state by one forward-Euler step
(:meth:`Controller.advance`); the plant is integrated between samples by fixed-step RK4
(:func:`rk4`) with ``substeps`` steps per sample. Optionally X comes from a
:class:`~rled_control.plant.camera.Camera` (``settings.camera``) with its own rate, latency and
jitter: the controller holds, or predicts forward, the newest delivered frame. With a compiled
kernel the same loop runs in :func:`rled_control.compiled.drive.run_sampled`, sample by sample
alike (noise draws included).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from rled_control.compiled import drive as compiled
from rled_control.controllers.base import BelievesVelocity
from rled_control.integration.early_stop import Interrupted as _Interrupted
from rled_control.integration.early_stop import Stalled as _Stalled
from rled_control.integration.early_stop import check_state as _check
from rled_control.integration.settings import MeasurementNoise
from rled_control.measurement import Measurement
from rled_control.plant.camera import CameraFeed
from rled_control.plant.rled_plant import SelfSteppingPlant
from rled_control.simulation.closed_loop import ClosedLoop
from rled_control.support.interrupts import hold_from_here

__all__ = ["rk4", "run_sampled"]


def rk4(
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


def run_sampled(loop: ClosedLoop) -> None:
    """Digital controller with zero-order hold; the plant by fixed-step RK4 between samples."""
    plant, controller, horizon, bar = loop.plant, loop.controller, loop.horizon, loop.bar
    if loop.kernel is not None:  # the same loop in the compiled kernel
        compiled.run_sampled(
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
        believed = (
            controller.believed_velocity if isinstance(controller, BelievesVelocity) else None
        )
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
    advance_plant = plant.advance if isinstance(plant, SelfSteppingPlant) else None
    if isinstance(plant, SelfSteppingPlant):
        plant.begin(xp)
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
                    xp = rk4(plant_derivative, t + j * h, xp, u, h)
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
        compiled.store_sampled_records(loop.recorder, controller, n, split, records, recorded)
        if camera is not None:
            loop.recorder.camera_frames = camera.frames()
