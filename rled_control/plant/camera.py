r"""The camera that measures X: its own frame rate, a latency, a seeded jitter (sampled-data).

The paper's X comes from a vision system, measured continuously and exactly. A real camera
exposes frame :math:`k` at :math:`t_k = k / f_{\mathrm{cam}}` and delivers it
:math:`\tau + \delta_k` later (latency :math:`\tau`, jitter
:math:`\delta_k \sim \mathcal U[0, \delta)`, seeded), while the digital controller samples
q, q̇ and I at its own rate :math:`f_c \ge f_{\mathrm{cam}}` (period :math:`h`). At control
sample :math:`i` the controller holds the newest frame delivered by then,

.. math::

    k(i) = \max\{k : a_k \le i\}, \qquad
    a_k = \left\lceil (t_k + \tau + \delta_k) / h \right\rceil,

and uses that frame predicted forward over its age with its own believed kinematics
(*predict*, the default) or the frame as it is (*hold*):

.. math::

    X_{\mathrm{seen}}(i) = X(e_{k(i)}) + \hat J(q_i, \hat\theta_J)\,\dot q_i\,(i - e_{k(i)})\,h
    \quad\text{or}\quad X(e_{k(i)}),

with :math:`e_k = \lfloor t_k / h \rfloor` the control sample at or before the exposure
(exposures are snapped to the control grid, so the effective delay lies in
:math:`[\tau, \tau + \delta + h)`). Before the first frame of the run arrives, the controller
holds the last frame taken before the run, which shows the rest position X(0) (assumption
A9: the arm is at rest before t = 0), i.e. frame 0's value.

**Why prediction is the default.** The paper's analysis assumes X exact and instantaneous;
it says nothing about either a hold or a prediction. A held frame stays a true measurement,
free of the model the controller is still estimating, but while the arm moves it is off by
:math:`J\dot q\,\text{age}`; the prediction uses only what the controller has (q, q̇, θ̂_J and
the frame's age) and is off by :math:`(J - \hat J)\dot q\,\text{age}` plus second-order terms,
smaller as soon as Ĵ is roughly right. Measured (``benchmarks/bench_camera.py``, the paper's
case 1 at 1 kHz, 30 Hz): up to 100 ms both settle alike; beyond, the hold slows down more
and stops converging between 1.2 and 1.5 s of latency (a sustained swing of ‖e‖ ≈ 0.5 m),
while with the prediction the loop only slows down (settled at 1-3 s of latency, still
converging at 5 s). With the composite kinematic term (Γ > 0) the difference is decisive:
the hold feeds the motion :math:`J\dot q\,\tau` to ε as if it were a kinematic error, and
the loop breaks at 300 ms on the paper's case; on a UR5 (default rules, Γ by their rule,
seeds 0-1) the hold slows the settling from 100 ms and neither the Γ = 0 nor the composite
run settles within 10 s from 300 ms, while with the prediction both settle up to 500 ms.

The whole schedule depends only on the settings, the control rate and the horizon, so it is
computed once (:meth:`Camera.schedule`) and the simulation loop only looks it up: the
camera is a model (:class:`Camera`, part of the run's
:class:`~rled_control.integration.settings.SimulationSettings`), and one run's frames are its data
(:class:`CameraFeed`, which the loop asks for what the controller sees, and which leaves the
:class:`CameraFrames` it delivered in the result).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement

__all__ = ["Camera", "CameraFeed", "CameraFrames", "CameraSchedule"]

#: Relative slack of the float → control-sample conversions (13 ms × 1 kHz = 13.000000000000002).
GRID_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CameraSchedule:
    """Which frame the controller holds at each control sample (arrays over the run).

    Attributes:
        exposure_times: t_k of each frame (F,). [s]
        arrival_times: t_k + τ + δ_k, when each frame reaches the controller (F,). [s]
        exposure_samples: e_k, the control sample whose true X the frame shows (F,).
        arrival_samples: a_k, the first control sample that may use the frame (F,).
        held_frame: k(i), the frame the controller holds at control sample i (count + 1,).
        exposed_frame: the frame exposed at control sample i, or −1 (count + 1,).
        age: (i − e_{k(i)}) h, the age of the held frame at control sample i (count + 1,). [s]
    """

    exposure_times: np.ndarray
    arrival_times: np.ndarray
    exposure_samples: np.ndarray
    arrival_samples: np.ndarray
    held_frame: np.ndarray
    exposed_frame: np.ndarray
    age: np.ndarray

    @property
    def frame_count(self) -> int:
        """Number of frames F exposed during the run."""
        return int(self.exposure_times.size)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidParameterError(name, value, "must be a number")
    number = float(value)
    if not math.isfinite(number):
        raise InvalidParameterError(name, value, "must be finite")
    return number


@dataclass(frozen=True)
class Camera:
    """A camera measuring X in sampled-data runs (``SimulationSettings(camera=...)``).

    Attributes:
        rate: frame rate f_cam, > 0 and at most the control rate (checked by
            :meth:`schedule`). [Hz]
        latency: τ ≥ 0, from exposure to delivery (the shortest delay). [s]
        jitter: δ ≥ 0, width of the uniform extra delay of each frame, δ_k ∈ [0, δ); below the
            frame period 1/rate, so that frames never arrive out of order. [s]
        seed: seed of the jitter draws (``numpy.random.default_rng``).
        predict: True (default): predict the newest frame forward with Ĵ(q, θ̂_J) q̇ over its
            age; False: hold it as it is (module docstring: why prediction is the default).

    Raises:
        InvalidParameterError: a rate that is not positive and finite, a negative or
            non-finite latency, a negative jitter or one that reorders frames (≥ 1/rate),
            a seed that is not an integer, or a ``predict`` that is not a bool.
    """

    rate: float  # [Hz]
    latency: float = 0.0  # [s]
    jitter: float = 0.0  # [s]
    seed: int = 0
    predict: bool = True

    def __post_init__(self) -> None:
        rate = _number("camera rate", self.rate)
        if rate <= 0.0:
            raise InvalidParameterError("camera rate", self.rate, "must be positive (> 0) [Hz]")
        latency = _number("camera latency", self.latency)
        if latency < 0.0:
            raise InvalidParameterError(
                "camera latency", self.latency, "must be >= 0 [s] (a frame cannot arrive early)"
            )
        jitter = _number("camera jitter", self.jitter)
        if jitter < 0.0:
            raise InvalidParameterError("camera jitter", self.jitter, "must be >= 0 [s]")
        if jitter >= 1.0 / rate:
            raise InvalidParameterError(
                "camera jitter",
                self.jitter,
                f"must be below the frame period 1/rate = {1.0 / rate:.6g} s, or frames "
                "could arrive out of order",
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise InvalidParameterError("camera seed", self.seed, "must be an integer")
        if not isinstance(self.predict, bool | np.bool_):
            raise InvalidParameterError("camera predict", self.predict, "must be true or false")
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "latency", latency)
        object.__setattr__(self, "jitter", jitter)
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "predict", bool(self.predict))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able settings (the keyword arguments of the constructor)."""
        return {
            "rate": self.rate,
            "latency": self.latency,
            "jitter": self.jitter,
            "seed": self.seed,
            "predict": self.predict,
        }

    def schedule(self, sample_rate: float, count: int) -> CameraSchedule:
        """The frame schedule of a run of control samples 0 … ``count`` at ``sample_rate``.

        Args:
            sample_rate: the control rate f_c. [Hz]
            count: the index of the last control sample (the run has count + 1 samples).

        Raises:
            InvalidParameterError: the camera rate exceeds the control rate (the controller
                could not use every frame), or a bad sample rate or count.
        """
        sample_rate = _number("sample_rate", sample_rate)
        if sample_rate <= 0.0:
            raise InvalidParameterError("sample_rate", sample_rate, "must be positive [Hz]")
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise InvalidParameterError("count", count, "must be an integer >= 0")
        if self.rate > sample_rate * (1.0 + GRID_TOLERANCE):
            raise InvalidParameterError(
                "camera rate",
                self.rate,
                f"must not exceed the control rate sample_rate = {sample_rate:g} Hz (the "
                "controller samples the camera; frames between samples would be lost)",
            )
        period = 1.0 / sample_rate
        horizon = count * period
        frames = int(math.floor(horizon * self.rate * (1.0 + GRID_TOLERANCE) + GRID_TOLERANCE)) + 1
        exposure_times = np.arange(frames) / self.rate
        rng = np.random.default_rng(self.seed)
        jitter = self.jitter * rng.random(frames) if self.jitter > 0.0 else np.zeros(frames)
        arrival_times = exposure_times + self.latency + jitter
        exposure_samples = np.floor(exposure_times * sample_rate + GRID_TOLERANCE).astype(np.int64)
        arrival_samples = np.ceil(arrival_times * sample_rate - GRID_TOLERANCE).astype(np.int64)
        arrival_samples = np.maximum(arrival_samples, exposure_samples)
        samples = np.arange(count + 1)
        held = np.searchsorted(arrival_samples, samples, side="right") - 1
        held = np.maximum(held, 0)  # before frame 0 arrives: the pre-run frame, X(0) (A9)
        exposed = np.full(count + 1, -1, dtype=np.int64)
        inside = exposure_samples <= count
        exposed[exposure_samples[inside]] = np.arange(frames)[inside]
        age = (samples - exposure_samples[held]) * period
        arrays = (exposure_times, arrival_times, exposure_samples, arrival_samples, held, exposed)
        for array in (*arrays, age):
            array.setflags(write=False)
        return CameraSchedule(*arrays, age)


@dataclass(frozen=True, eq=False)
class CameraFrames:
    """The frames a camera exposed during one run (F frames; the last may arrive after it).

    Attributes:
        exposure_times: t_k, when each frame was exposed (F,). [s]
        arrival_times: t_k + τ + δ_k, when it reached the controller (F,). [s]
        X: the task position each frame showed (with the measurement noise, if any) (F, m).
            [m]
    """

    exposure_times: np.ndarray
    arrival_times: np.ndarray
    X: np.ndarray  # noqa: N815 (paper symbol)

    def __post_init__(self) -> None:
        for name in ("exposure_times", "arrival_times", "X"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        count = self.exposure_times.shape[0]
        if (
            self.exposure_times.ndim != 1
            or self.arrival_times.shape != (count,)
            or self.X.ndim != 2
            or self.X.shape[0] != count
        ):
            raise InvalidParameterError(
                "camera frames",
                (self.exposure_times.shape, self.arrival_times.shape, self.X.shape),
                "need exposure_times (F,), arrival_times (F,) and X (F, m)",
            )

    @property
    def count(self) -> int:
        """Number of frames F."""
        return int(self.exposure_times.shape[0])

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays by field name (inverse of :meth:`from_arrays`)."""
        return {
            "exposure_times": self.exposure_times,
            "arrival_times": self.arrival_times,
            "X": self.X,
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any]) -> CameraFrames:
        """The frames of :meth:`to_arrays`."""
        return cls(arrays["exposure_times"], arrays["arrival_times"], arrays["X"])


class CameraFeed:
    r"""What the controller sees of X during one sampled-data run (a camera's per-run data).

    At control sample i, :meth:`measure` stores the frame exposed there (the X it is given)
    and returns the measurement with X replaced by the newest delivered frame, predicted
    forward by :math:`\hat J \dot q \cdot \text{age}` when the camera predicts (module
    docstring).

    Args:
        camera: the camera.
        sample_rate: the control rate. [Hz]
        count: the index of the run's last control sample.
        m: the task dimension.
        believed_velocity: ``(q, q̇, controller state) -> Ĵ(q, θ̂_J) q̇``, needed when the
            camera predicts (``SPIDController.believed_velocity``).

    Raises:
        InvalidParameterError: the camera is faster than the control rate, or it predicts
            and no believed velocity is given.
    """

    def __init__(
        self,
        camera: Camera,
        sample_rate: float,
        count: int,
        m: int,
        believed_velocity: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None,
    ) -> None:
        if camera.predict and believed_velocity is None:
            raise InvalidParameterError(
                "camera predict",
                True,
                "a predicting camera needs a controller with believed kinematics "
                "(believed_velocity); give predict: false to hold the frames",
            )
        self._schedule = camera.schedule(sample_rate, count)
        self._exposed = self._schedule.exposed_frame.tolist()
        self._held = self._schedule.held_frame.tolist()
        self._age = self._schedule.age.tolist()
        self._believed_velocity = believed_velocity if camera.predict else None
        self._images = np.full((self._schedule.frame_count, m), np.nan)  # [m]
        self._captured = 0

    def measure(self, sample: int, measurement: Measurement, state: np.ndarray) -> Measurement:
        """What the controller sees at control sample ``sample`` (q, q̇, I as given)."""
        frame = self._exposed[sample]
        if frame >= 0:
            self._images[frame] = measurement.X
            self._captured = frame + 1
        X = self._images[self._held[sample]]  # noqa: N806 (paper symbol)
        if self._believed_velocity is not None:  # X̂ = X_frame + Ĵ q̇ · age
            age = self._age[sample]
            X = X + age * self._believed_velocity(measurement.q, measurement.qd, state)  # noqa: N806
        return Measurement(X, measurement.q, measurement.qd, measurement.I)

    def frames(self) -> CameraFrames:
        """The frames captured so far (all of a finished run's)."""
        done = self._captured
        return CameraFrames(
            self._schedule.exposure_times[:done],
            self._schedule.arrival_times[:done],
            self._images[:done],
        )
