"""The camera (rled_control.plant.camera) and its use by the sampled-data loop.

The schedule is checked against schedules worked out by hand; the loop against a recording
controller that sees exactly what the SP-ID controller sees.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.controllers.spid.law import SPIDController
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import MeasurementNoise, SimulationSettings
from rled_control.measurement import Measurement
from rled_control.plant.camera import Camera
from rled_control.results.result import SimulationResult
from rled_control.scenario import ResolvedScenario, load_scenario
from rled_control.simulation.run import run_closed_loop
from tests.arms import REPO
from tests.wrapped import WrappedController

SERIES = ("t", "q", "qd", "I", "I_d", "u", "X", "theta_J", "theta_K", "theta_L")


@cache
def paper_case() -> ResolvedScenario:
    """configs/paper_case1.yaml, resolved."""
    return load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()


def sampled(camera: Camera | None = None, **changes: Any) -> SimulationSettings:
    """Paper case 1's settings in sampled mode at 1 kHz, recorded at every sample.

    On the Python path: the compiled loop has no camera, and the camera-less runs these are
    compared with bit for bit must be computed by the same code.
    """
    values: dict[str, Any] = {
        "mode": "sampled",
        "output_rate": 1000.0,
        "backend": "python",
        **changes,
    }
    return dataclasses.replace(paper_case().simulation, camera=camera, **values)


class Recording(WrappedController):
    """An SP-ID controller that records every measurement it is given (the test's eyes)."""

    def __init__(self, inner: SPIDController) -> None:
        super().__init__(inner)
        self.seen: list[Measurement] = []
        self.states: list[np.ndarray] = []

    def step(self, measurement: Measurement, state: np.ndarray) -> Any:  # noqa: D102
        self.seen.append(Measurement(*(np.array(v) for v in measurement)))
        self.states.append(state.copy())
        return self.inner.step(measurement, state)


class BelievingRecording(Recording):
    """A recording controller with the SP-ID controller's believed kinematics (for predict)."""

    def believed_velocity(self, q: np.ndarray, qd: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Ĵ(q, θ̂_J) q̇ of the SP-ID controller."""
        return self.inner.believed_velocity(q, qd, state)


def recorded_run(camera: Camera | None, horizon: float = 0.3) -> tuple[Recording, Any]:
    """Paper case 1, sampled at 1 kHz, recorded at every control sample."""
    resolved = paper_case()
    controller = BelievingRecording(resolved.controller())
    result = run_closed_loop(
        resolved.plant(), controller, resolved.q0, horizon, sampled(camera), progress=False
    )
    return controller, result


# ---------------------------------------------------------------------------- schedule


def test_schedule_of_a_50_hz_camera_with_13_ms_latency_at_1_khz() -> None:
    """50 Hz, τ = 13 ms, 1 kHz, 0.1 s: the frame held at each sample, worked out by hand.

    Frames are exposed at 0, 20, …, 100 ms and arrive 13 ms later (13, 33, 53, 73, 93, 113
    ms). Until frame 1 arrives at 33 ms the controller holds frame 0 (before 13 ms: the
    pre-run frame, which shows the same rest position); frame 5 arrives after the run.
    """
    schedule = Camera(rate=50.0, latency=0.013).schedule(1000.0, 100)
    np.testing.assert_allclose(schedule.exposure_times, [0.0, 0.02, 0.04, 0.06, 0.08, 0.1])
    np.testing.assert_array_equal(schedule.exposure_samples, [0, 20, 40, 60, 80, 100])
    np.testing.assert_array_equal(schedule.arrival_samples, [13, 33, 53, 73, 93, 113])
    held = [0] * 33 + [1] * 20 + [2] * 20 + [3] * 20 + [4] * 8
    np.testing.assert_array_equal(schedule.held_frame, held)
    exposed = np.full(101, -1)
    exposed[[0, 20, 40, 60, 80, 100]] = [0, 1, 2, 3, 4, 5]
    np.testing.assert_array_equal(schedule.exposed_frame, exposed)
    # ages: 12 ms at sample 12 (frame 0), 13 ms when frame 1 arrives, 32 ms just before frame 2
    np.testing.assert_allclose(
        schedule.age[[12, 33, 52, 53, 100]], [0.012, 0.013, 0.032, 0.013, 0.02]
    )


def test_schedule_of_a_camera_whose_rate_does_not_divide_the_control_rate() -> None:
    """30 Hz, no latency, 1 kHz: exposures 0, 33.3, 66.7, 100 ms snap to samples 0, 33, 66, 100.

    A frame exposed between samples shows the sample before it and arrives at the sample
    after it (34, 67): the snapping adds at most one control period of delay.
    """
    schedule = Camera(rate=30.0).schedule(1000.0, 100)
    np.testing.assert_array_equal(schedule.exposure_samples, [0, 33, 66, 100])
    np.testing.assert_array_equal(schedule.arrival_samples, [0, 34, 67, 100])
    held = [0] * 34 + [1] * 33 + [2] * 33 + [3]
    np.testing.assert_array_equal(schedule.held_frame, held)
    np.testing.assert_allclose(schedule.age[[33, 34, 66, 67, 100]], [0.033, 0.001, 0.033, 0.001, 0])


def test_jitter_is_seeded_bounded_and_never_reorders_frames() -> None:
    """Arrival delays lie in [τ, τ + δ); the same seed repeats them, another seed does not."""
    camera = Camera(rate=60.0, latency=0.02, jitter=0.015, seed=7)
    first, again = camera.schedule(1000.0, 2000), camera.schedule(1000.0, 2000)
    np.testing.assert_array_equal(first.arrival_times, again.arrival_times)
    delay = first.arrival_times - first.exposure_times
    assert np.all(delay >= 0.02) and np.all(delay < 0.035) and np.std(delay) > 0.003
    assert np.all(np.diff(first.arrival_times) > 0.0) and np.all(np.diff(first.held_frame) >= 0)
    other = Camera(rate=60.0, latency=0.02, jitter=0.015, seed=8).schedule(1000.0, 2000)
    assert not np.array_equal(first.arrival_times, other.arrival_times)


BAD_CAMERAS = {
    "negative latency": (dict(rate=30.0, latency=-0.01), "latency.*>= 0"),
    "zero rate": (dict(rate=0.0), "rate.*positive"),
    "nan rate": (dict(rate=float("nan")), "rate.*finite"),
    "text rate": (dict(rate="fast"), "rate.*number"),
    "negative jitter": (dict(rate=30.0, jitter=-0.001), "jitter.*>= 0"),
    "reordering jitter": (dict(rate=50.0, jitter=0.02), "jitter.*frame period.*0.02.*order"),
    "float seed": (dict(rate=30.0, seed=1.5), "seed.*integer"),
    "text predict": (dict(rate=30.0, predict="yes"), "predict"),
}


@pytest.mark.parametrize("case", list(BAD_CAMERAS), ids=list(BAD_CAMERAS))
def test_bad_camera_settings_are_clear_errors(case: str) -> None:
    """Each bad setting raises InvalidParameterError (a ValueError) naming it and the rule."""
    settings, message = BAD_CAMERAS[case]
    with pytest.raises(InvalidParameterError, match=message) as info:
        Camera(**settings)  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError) and info.value.name.startswith("camera")


def test_a_camera_faster_than_the_control_rate_is_refused() -> None:
    """A 2 kHz camera on a 1 kHz controller raises, naming both rates (also in the settings)."""
    with pytest.raises(InvalidParameterError, match="camera rate.*exceed.*1000 Hz"):
        Camera(rate=2000.0).schedule(1000.0, 10)
    with pytest.raises(InvalidParameterError, match="camera rate.*exceed.*500 Hz"):
        sampled(Camera(rate=2000.0), sample_rate=500.0)


def test_a_camera_needs_sampled_mode_and_a_predicting_one_believed_kinematics() -> None:
    """A camera in continuous mode, or predict=True without believed_velocity, is refused."""
    resolved = paper_case()
    with pytest.raises(InvalidParameterError, match="mode: sampled") as info:
        SimulationSettings(camera=Camera(rate=30.0))
    assert info.value.name == "camera"
    with pytest.raises(InvalidParameterError, match="believed kinematics"):
        run_closed_loop(
            resolved.plant(),
            Recording(resolved.controller()),
            resolved.q0,
            0.01,
            sampled(Camera(rate=30.0, predict=True)),
        )


# --------------------------------------------------------------------------- in the loop


def test_the_controller_holds_the_newest_delivered_frame(tmp_path: Path) -> None:
    """50 Hz, τ = 13 ms: the controller sees the true X of the held frame's exposure sample.

    q, q̇ and I are always current; the settings are in the record, the frames in the result
    (and both survive a save and a load).
    """
    camera = Camera(rate=50.0, latency=0.013, predict=False)
    controller, result = recorded_run(camera)
    schedule = camera.schedule(1000.0, result.t.size - 1)
    seen = np.array([m.X for m in controller.seen])
    exposure = schedule.exposure_samples[schedule.held_frame]
    np.testing.assert_array_equal(seen, result.X[exposure])
    np.testing.assert_array_equal(np.array([m.q for m in controller.seen]), result.q)
    assert np.max(np.abs(seen - result.X)) > 1e-3  # the hold is visible while the arm moves
    assert result.record.simulation.camera == camera
    frames = result.camera_frames
    assert frames is not None and frames.count == 16
    np.testing.assert_array_equal(frames.X, result.X[schedule.exposure_samples[:16]])
    np.testing.assert_array_equal(frames.arrival_times, schedule.arrival_times[:16])
    path = result.save(tmp_path / "camera_run")
    loaded = SimulationResult.load(path)
    assert loaded.record.simulation.camera == camera and loaded.camera_frames is not None
    np.testing.assert_array_equal(loaded.camera_frames.X, frames.X)


def test_a_predicting_camera_adds_the_believed_motion_over_the_frame_age() -> None:
    """predict=True: X_seen = X(exposure) + age · Ĵ(q, θ̂_J) q̇, with the controller's θ̂_J."""
    camera = Camera(rate=50.0, latency=0.013)
    assert camera.predict  # the default
    controller, result = recorded_run(camera)
    schedule = camera.schedule(1000.0, result.t.size - 1)
    exposure = schedule.exposure_samples[schedule.held_frame]
    for i in range(0, result.t.size, 7):
        measurement, state = controller.seen[i], controller.states[i]
        velocity = controller.inner.believed_velocity(measurement.q, measurement.qd, state)
        np.testing.assert_allclose(
            measurement.X, result.X[exposure[i]] + schedule.age[i] * velocity, atol=1e-15
        )


def test_a_camera_at_the_control_rate_without_latency_is_the_camera_less_run() -> None:
    """A 1 kHz camera without latency is the camera-less run, bit for bit (noise included).

    Also with the prediction: the frame's age is 0 at every sample. 500 Hz (held) is close:
    X is held one extra millisecond every other sample, so the differences are of order
    ‖Ẋ‖ · 1 ms.
    """
    resolved = paper_case()
    noise = MeasurementNoise(position_std=1e-4, velocity_std=1e-3, seed=3)

    def run(camera: Camera | None) -> Any:
        return run_closed_loop(
            resolved.plant(),
            resolved.controller(),
            resolved.q0,
            1.0,
            sampled(camera, noise=noise),
            progress=False,
        )

    plain, half = run(None), run(Camera(rate=500.0, predict=False))
    for same in (run(Camera(rate=1000.0)), run(Camera(rate=1000.0, predict=False))):
        for field in SERIES:
            np.testing.assert_array_equal(getattr(plain, field), getattr(same, field), field)
    gap = np.max(np.abs(plain.X - half.X))
    assert 0.0 < gap < 2e-3  # [m]: ‖Ẋ‖ ≲ 1 m/s, one period of hold


def test_jittered_runs_are_reproducible() -> None:
    """The same jittered camera gives the same run; another seed gives another run."""
    runs = [recorded_run(Camera(60.0, 0.01, jitter=0.01, seed=s))[1] for s in (4, 4, 5)]
    np.testing.assert_array_equal(runs[0].u, runs[1].u)
    assert not np.array_equal(runs[0].u, runs[2].u)


def test_paper_case_converges_with_a_30_hz_camera_and_33_ms_latency() -> None:
    """Paper case 1 at 1 kHz with X from a 30 Hz camera 33 ms late meets the paper's tolerances.

    ‖e‖ ≤ 1 mm from 5 s on and ≤ 0.2 mm at 10 s, with the prediction and with the hold.
    """
    resolved = paper_case()
    for predict in (True, False):
        camera = Camera(rate=30.0, latency=0.033, predict=predict)
        result = run_closed_loop(
            resolved.plant(),
            resolved.controller(),
            resolved.q0,
            10.0,
            sampled(camera, output_rate=100.0),
            progress=False,
        )
        error = np.linalg.norm(result.e, axis=1)
        assert np.max(error[result.t >= 5.0]) < 1e-3 and error[-1] < 2e-4
        assert result.camera_frames is not None and result.camera_frames.count == 301
