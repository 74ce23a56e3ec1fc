"""The ``simulation`` section of a scenario: how to integrate, with its noise and camera.

:class:`SimulationConfig` describes a
:class:`~rled_control.integration.settings.SimulationSettings` (which owns the rules; its errors
are reported at the key here); :class:`NoiseConfig` and :class:`CameraConfig` are its
``noise`` and ``camera`` subsections (sampled mode only).
"""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from rled_control.config.values import (
    ConfigSection,
    NonNegativeReal,
    PositiveReal,
    config_value_error,
    key_path,
)
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import MeasurementNoise, SimulationSettings
from rled_control.plant.camera import Camera

__all__ = ["CameraConfig", "NoiseConfig", "SimulationConfig"]


class NoiseConfig(ConfigSection):
    """Gaussian measurement noise of the sampled-data controller, and its seed.

    Each standard deviation is zero unless given (the paper simulates noise-free
    measurements), so a section names only the noise it adds.

    Attributes:
        position_std: standard deviation on each task coordinate of X.  # [m]
        velocity_std: standard deviation on each joint velocity.  # [rad/s]
        seed: seed of the noise generator.
    """

    position_std: NonNegativeReal = 0.0  # [m]
    velocity_std: NonNegativeReal = 0.0  # [rad/s]
    seed: int = 0


class CameraConfig(ConfigSection):
    """The camera that measures X in a sampled-data run, an **extension** (the paper's X is exact).

    Frames are exposed at ``rate`` and reach the controller ``latency`` plus a seeded jitter
    later; the controller holds the newest frame, predicted forward with its believed
    kinematics by default (:mod:`rled_control.plant.camera` says why). Off unless given (the paper
    configs give none).

    Attributes:
        rate: frame rate, at most ``simulation.sample_rate``.  # [Hz]
        latency: delay from exposure to delivery, >= 0.  # [s]
        jitter: width of the uniform extra delay of each frame, >= 0 and below the frame
            period 1/rate (frames never overtake each other).  # [s]
        seed: seed of the jitter draws.
        predict: predict the newest frame forward with Ĵ(q, θ̂_J) q̇ over its age (true,
            the default), or hold it as it is (false).
    """

    rate: PositiveReal  # [Hz]
    latency: NonNegativeReal = 0.0  # [s]
    jitter: NonNegativeReal = 0.0  # [s]
    seed: int = 0
    predict: bool = True


class SimulationConfig(ConfigSection):
    """How to integrate the closed loop: the scenario's :class:`SimulationSettings`.

    The defaults are the paper reproduction's (``configs/paper_case1.yaml`` states them):
    LSODA at ``rtol = 1e-8``, ``atol = 1e-10`` is tight enough that the reproduced figures
    do not move with the tolerance, and that is why a hand-written config gets it. It is not
    the fastest: :func:`rled_control.design.from_arm.scenario_from_arm` writes ``rtol = atol =
    1e-6`` (:data:`rled_control.design.from_arm.SOLVER_RTOL` gives the measurements), and a slow run
    of your own may want the same. The rates: 1 kHz, a usual servo rate, at which the paper's
    current loop is stable in sampled mode (K_D Δt / L = 0.3 < 2), and which resolves its figures.
    See :class:`rled_control.integration.settings.SimulationSettings`, which owns the rules (noise
    only in sampled mode, ...) and whose errors name the key here.

    Attributes:
        mode: ``continuous`` (controller inside the ODE) or ``sampled`` (zero-order hold).
        method: :func:`scipy.integrate.solve_ivp` method (continuous mode).
        rtol: relative tolerance (continuous mode).
        atol: absolute tolerance (continuous mode).
        sample_rate: controller rate in ``sampled`` mode.  # [Hz]
        output_rate: rate of the stored trajectory.  # [Hz]
        noise: measurement noise (``sampled`` mode only), or ``None`` (the paper's).
        camera: the camera that measures X (``sampled`` mode only), or ``None`` (the
            paper's exact, instantaneous X).
        max_evaluations_per_second: the solver's stall budget (continuous mode): a run
            stops, keeping its record, past 20,000 + this × the simulated time right-hand
            sides (:class:`~rled_control.integration.settings.SimulationSettings` says why 50,000).
        max_wall_time: a wall-clock stall budget, or ``None`` (none).  # [s]
        backend: ``auto`` (the compiled closed loop when available, else Python),
            ``compiled`` (required) or ``python``; the record says which ran and why.
        integrator: ``auto`` (the kernel's integrator for BDF, Radau and LSODA on the
            compiled backend), ``scipy`` (SciPy's solver always) or ``compiled`` (required);
            see :attr:`~rled_control.integration.settings.SimulationSettings.integrator`.
    """

    mode: Literal["continuous", "sampled"] = "continuous"
    method: Literal["RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"] = "LSODA"
    rtol: PositiveReal = 1e-8
    atol: PositiveReal = 1e-10
    sample_rate: PositiveReal = 1000.0  # [Hz]
    output_rate: PositiveReal = 1000.0  # [Hz]
    noise: NoiseConfig | None = None
    camera: CameraConfig | None = None
    max_evaluations_per_second: PositiveReal = 50_000.0
    max_wall_time: PositiveReal | None = None  # [s]
    backend: Literal["auto", "compiled", "python"] = "auto"
    integrator: Literal["auto", "scipy", "compiled"] = "auto"

    def settings(self) -> SimulationSettings:
        """The :class:`~.simulation.settings.SimulationSettings` this section describes."""
        noise = None if self.noise is None else MeasurementNoise(**self.noise.model_dump())
        camera = None if self.camera is None else Camera(**self.camera.model_dump())
        return SimulationSettings(
            mode=self.mode,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            sample_rate=self.sample_rate,
            output_rate=self.output_rate,
            noise=noise,
            camera=camera,
            max_evaluations_per_second=self.max_evaluations_per_second,
            max_wall_time=self.max_wall_time,
            backend=self.backend,
            integrator=self.integrator,
        )

    @model_validator(mode="after")
    def _valid_settings(self) -> SimulationConfig:
        try:
            self.settings()
        except InvalidParameterError as error:
            # noise and a camera are checked against the mode: the section as a whole is
            # wrong; a camera's own settings ("camera rate", ...) are its keys
            if error.name in ("noise", "camera"):
                subpath = ""
            elif error.name.startswith("camera "):
                subpath = ".camera" + key_path(error.name.removeprefix("camera "))
            else:
                subpath = key_path(error.name)
            raise config_value_error("settings", error.requirement, subpath) from None
        return self
