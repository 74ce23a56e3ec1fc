"""How a closed loop is integrated: one frozen value, :class:`SimulationSettings`.

:func:`rled_control.simulation.run.run_closed_loop` takes a :class:`SimulationSettings`; a
scenario's ``simulation:`` section produces one
(:meth:`rled_control.scenario.SimulationConfig.settings`), and the run's record
(:class:`rled_control.results.record.RunRecord`) stores it. The settings own their invariants (known
mode and method, positive rates and tolerances, noise and a camera only in
sampled mode, a camera no faster than the controller):
a bad value raises :class:`~rled_control.errors.InvalidParameterError` naming the setting, and
the config layer maps that name onto its path.

The defaults are the paper reproduction's (``configs/paper_case1.yaml``): LSODA at
``rtol = 1e-8``, ``atol = 1e-10``, tight enough that the reproduced figures do not change with
the tolerance (``tests/test_simulation.py`` checks LSODA against BDF at 1e-10/1e-12). They are
not the fastest: an arm built by :mod:`rled_control.design.from_arm` runs at ``rtol = atol = 1e-6``
(:data:`rled_control.design.from_arm.SOLVER_RTOL` says why), and LSODA at 1e-8 can crawl where the
projection (14) switches the adaptation rate on and off.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from scipy import integrate

from rled_control.errors import InvalidParameterError
from rled_control.plant.camera import Camera

__all__ = [
    "BACKENDS",
    "INTEGRATORS",
    "KERNEL_METHODS",
    "MAX_RATE",
    "MAX_SAMPLES",
    "MIN_HORIZON",
    "check_sample_counts",
    "MODES",
    "SOLVERS",
    "MeasurementNoise",
    "SimulationSettings",
    "require_horizon",
    "require_positive",
]

#: ODE methods accepted in continuous mode
SOLVERS: dict[str, type[integrate.OdeSolver]] = {
    "LSODA": integrate.LSODA,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "RK45": integrate.RK45,
    "RK23": integrate.RK23,
    "DOP853": integrate.DOP853,
}

#: Which integrator a compiled continuous run uses (:mod:`rled_control.compiled.integrate`):
#: ``auto`` the kernel's own (SciPy's BDF ported to C++) when the method is one of
#: :data:`KERNEL_METHODS`, else SciPy's; ``scipy`` SciPy's solver on the kernel's right-hand
#: side (the reference); ``compiled`` the kernel's, or an error.
INTEGRATORS = ("auto", "scipy", "compiled")

#: The continuous-mode methods the kernel's integrator stands for: the stiff ones (the loop
#: has a 10 ms electrical time constant, large K_D and stiff joint stops). It is SciPy's BDF
#: at the run's rtol, atol and max_step; for Radau and LSODA it takes other steps than they
#: would, so a run agrees with theirs at the tolerance, not to the bit.
KERNEL_METHODS = ("BDF", "Radau", "LSODA")

#: simulation modes
MODES = ("continuous", "sampled")

#: Which code computes a run (:mod:`rled_control.compiled.selection`): ``auto`` the compiled
#: kernel when it builds and implements the run, else the Python path (the record says why);
#: ``compiled`` the kernel or an error; ``python`` the Python path.
BACKENDS = ("auto", "compiled", "python")

#: Shortest horizon a run accepts [s]. One microsecond: an order of magnitude below the
#: fastest time constant of the motor models (L/R, 10 µs and up for real armatures), so no
#: meaningful run is shorter; and far above the scales where the solvers stop working (LSODA
#: never leaves t = 0 for a horizon of 1e-300 s, and the output grid rounds times to 1e-12 s).
MIN_HORIZON = 1e-6  # [s]

#: Most samples a run counts: output samples (horizon × output rate) and, in sampled mode,
#: controller samples (horizon × sample rate). The counts are int64 in the code that uses
#: them (the compiled kernel's sample index, NumPy's array sizes and ``arange``), so they
#: must stay below 2^63; 2^62 leaves room for the few rows added to a count (the horizon
#: itself, the recorder's spare row). Long before it, the record-size check
#: (:mod:`rled_control.results.record_size`) refuses a record that would not fit in memory; this
#: bound is for the counts that memory does not limit (controller samples) and for a
#: product that is not even a finite number (``1e308 × 1000``).
MAX_SAMPLES = 2**62
#: Highest sample or output rate [Hz]: MAX_SAMPLES samples in MIN_HORIZON, so that a run of
#: the shortest horizon can still count its samples (4.61e24 Hz).
MAX_RATE = MAX_SAMPLES / MIN_HORIZON  # [Hz]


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
        object.__setattr__(self, "seed", int(self.seed))


def require_positive(name: str, value: float) -> float:
    """``value`` as a float; InvalidParameterError naming ``name`` unless finite and > 0."""
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise InvalidParameterError(name, value, "must be positive (> 0) and finite")
    return number


def require_horizon(value: float) -> float:
    """A run's horizon as a float; InvalidParameterError unless finite and >= MIN_HORIZON."""
    number = float(value)
    if not (math.isfinite(number) and number >= MIN_HORIZON):
        raise InvalidParameterError(
            "horizon", value, f"must be finite and at least {MIN_HORIZON:g} s (MIN_HORIZON)"
        )
    return number


def check_sample_counts(horizon: float, settings: SimulationSettings) -> None:
    """Refuse a horizon whose sample counts at these settings exceed :data:`MAX_SAMPLES`.

    The counts: output samples, horizon × :attr:`SimulationSettings.recorded_rate`, and in
    sampled mode controller samples, horizon × ``sample_rate``.

    Raises:
        SampleCountError: a count above :data:`MAX_SAMPLES` (an ``InvalidParameterError``
            named ``horizon``, with the longest horizon and the highest rate that fit).
    """
    from rled_control.errors import SampleCountError

    rates = [("output_rate", settings.recorded_rate)]
    if settings.mode == "sampled":
        rates.append(("sample_rate", settings.sample_rate))
    for name, rate in rates:
        samples = float(horizon) * rate  # inf when the product overflows
        if not samples <= MAX_SAMPLES:
            raise SampleCountError(
                horizon=float(horizon),
                rate_name=name,
                rate=rate,
                samples=samples,
                max_samples=MAX_SAMPLES,
            )


@dataclass(frozen=True)
class SimulationSettings:
    """How :func:`~rled_control.simulation.run.run_closed_loop` integrates the closed loop.

    Attributes:
        mode: ``"continuous"`` (controller inside one ODE) or ``"sampled"`` (a digital
            controller with zero-order hold).
        method: ODE method in continuous mode, one of :data:`SOLVERS`; the paper
            reproduction's LSODA by default.
        rtol: relative tolerance of the ODE solver (continuous mode); the paper
            reproduction's 1e-8 by default (see the module docstring).
        atol: absolute tolerance of the ODE solver (continuous mode); the paper
            reproduction's 1e-10 by default. [rad, m, A, ...]
        max_step: largest ODE step (continuous mode); no limit by default. [s]
        sample_rate: controller rate in sampled mode; 1 kHz, a usual servo rate, at which
            the paper's current loop is stable (K_D Δt / L = 0.3 < 2). [Hz]
        substeps: RK4 steps of the plant per controller sample (sampled mode, >= 1); one is
            converged at 1 kHz (``tests/test_simulation.py``).
        output_rate: rate of the recorded samples (sampled mode: rounded to a whole number
            of controller samples, :attr:`output_stride`); 1 kHz resolves the paper's
            figures. [Hz]
        noise: measurement noise on X and q̇ (sampled mode only), or ``None``. With a
            camera, a frame carries the noise drawn at its exposure sample.
        camera: the :class:`~rled_control.plant.camera.Camera` that measures X (sampled mode only,
            at most ``sample_rate``), or ``None`` (default): X at every control sample,
            without delay, as in the paper.
        max_state: divergence bound on |state entries|.
        max_joint_velocity: divergence bound on |q̇|. [rad/s]
        max_evaluations_per_second: stall bound (continuous mode): the run stops when the
            solver has used more than 20,000 + this × (simulated time) right-hand-side
            evaluations. 50,000 per simulated second is 10-100 times what the runs of the
            paper configs and of the default rules take (500-5,000); a solver above it is
            crawling (step size collapsing), deterministically so.
        max_wall_time: stall bound in wall-clock seconds, or ``None`` (default: results do
            not depend on the machine's speed); checked at every solver step in continuous
            mode and every 1 % of the samples in sampled mode. [s]
        backend: which code computes the run, one of :data:`BACKENDS`: ``"auto"`` (default)
            the compiled kernel of :mod:`rled_control.compiled` when it is available and
            implements the run, else the Python path; ``"python"`` always the Python path;
            ``"compiled"`` the kernel or
            :class:`~rled_control.errors.CompiledBackendUnavailableError`. Both give the same
            trajectories to round-off (the same integrators, the same equations); the record
            says which ran and why (:class:`~rled_control.results.record.BackendRecord`).
        integrator: which integrator a compiled continuous run uses, one of
            :data:`INTEGRATORS`: ``"auto"`` (default) the kernel's (SciPy's BDF in C++, no
            Python between output samples) for a method of :data:`KERNEL_METHODS`, else
            SciPy's; ``"scipy"`` SciPy's solver (the reference the compiled right-hand side
            matches to round-off); ``"compiled"`` the kernel's (the method must be one of
            :data:`KERNEL_METHODS` and the backend not ``"python"``). The kernel's agrees with
            SciPy's at the tolerance, not to the bit; the record's backend entry says which
            ran. The Python backend always uses SciPy's.

    Raises:
        InvalidParameterError: an unknown mode or method, a rate, tolerance or bound that is
            not positive and finite, ``substeps`` < 1, noise or a camera outside sampled
            mode, a camera faster than ``sample_rate``, or an unknown backend; the error's
            ``name`` is the setting's.
    """

    mode: str = "continuous"
    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10  # [rad, m, A, ...]
    max_step: float = math.inf  # [s]
    sample_rate: float = 1000.0  # [Hz]
    substeps: int = 1
    output_rate: float = 1000.0  # [Hz]
    noise: MeasurementNoise | None = None
    camera: Camera | None = None
    max_state: float = 1e6
    max_joint_velocity: float = 1e3  # [rad/s]
    max_evaluations_per_second: float = 50_000.0
    max_wall_time: float | None = None  # [s]
    backend: str = "auto"
    integrator: str = "auto"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidParameterError("mode", self.mode, f"must be one of {list(MODES)}")
        if self.backend not in BACKENDS:
            raise InvalidParameterError("backend", self.backend, f"must be one of {list(BACKENDS)}")
        if self.mode == "continuous" and self.method not in SOLVERS:
            raise InvalidParameterError("method", self.method, f"must be one of {list(SOLVERS)}")
        if self.integrator not in INTEGRATORS:
            raise InvalidParameterError(
                "integrator", self.integrator, f"must be one of {list(INTEGRATORS)}"
            )
        if self.integrator == "compiled" and self.mode == "continuous":
            if self.method not in KERNEL_METHODS:
                raise InvalidParameterError(
                    "integrator",
                    self.integrator,
                    f"the compiled integrator stands for the methods {list(KERNEL_METHODS)}, "
                    f"not {self.method}; use integrator: scipy or auto",
                )
            if self.backend == "python":
                raise InvalidParameterError(
                    "integrator",
                    self.integrator,
                    "the compiled integrator needs the compiled backend (backend: auto or "
                    "compiled), not backend: python",
                )
        for name in (
            "rtol",
            "atol",
            "sample_rate",
            "output_rate",
            "max_state",
            "max_evaluations_per_second",
        ):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        for name in ("sample_rate", "output_rate"):
            if getattr(self, name) > MAX_RATE:
                raise InvalidParameterError(
                    name,
                    getattr(self, name),
                    f"must be at most {MAX_RATE:.3g} Hz (MAX_RATE: 2^62 samples, the most a "
                    f"run counts, in the shortest horizon {MIN_HORIZON:g} s), got "
                    f"{getattr(self, name):g} Hz",
                )
        object.__setattr__(
            self,
            "max_joint_velocity",
            require_positive("max_joint_velocity", self.max_joint_velocity),
        )
        if self.max_wall_time is not None:
            object.__setattr__(
                self, "max_wall_time", require_positive("max_wall_time", self.max_wall_time)
            )
        max_step = float(self.max_step)
        if not max_step > 0.0:  # +inf (no limit) is allowed
            raise InvalidParameterError("max_step", self.max_step, "must be > 0 (inf: no limit)")
        object.__setattr__(self, "max_step", max_step)
        substeps = self.substeps
        if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
            raise InvalidParameterError("substeps", substeps, "must be an integer >= 1")
        object.__setattr__(self, "substeps", int(substeps))
        if self.noise is not None:
            if not isinstance(self.noise, MeasurementNoise):
                raise InvalidParameterError("noise", self.noise, "must be a MeasurementNoise")
            if self.mode != "sampled":
                raise InvalidParameterError(
                    "noise",
                    self.noise,
                    "measurement noise needs mode: sampled (mode='sampled'); a continuous-time "
                    "ODE right-hand side must be deterministic",
                )
        if self.camera is not None:
            if not isinstance(self.camera, Camera):
                raise InvalidParameterError(
                    "camera", self.camera, "must be a rled_control.plant.camera.Camera"
                )
            if self.mode != "sampled":
                raise InvalidParameterError(
                    "camera",
                    self.camera.to_dict(),
                    "a camera needs mode: sampled (mode='sampled'): its frames arrive at "
                    "control samples",
                )
            self.camera.schedule(self.sample_rate, 0)  # the camera's own rate checks

    @property
    def output_stride(self) -> int:
        """Controller samples per recorded sample in sampled mode (1 in continuous mode)."""
        if self.mode != "sampled":
            return 1
        return max(1, int(round(self.sample_rate / self.output_rate)))

    @property
    def recorded_rate(self) -> float:
        """The rate of the recorded samples [Hz].

        :attr:`output_rate`, in sampled mode rounded to ``sample_rate / output_stride``.
        """
        if self.mode != "sampled":
            return self.output_rate
        return self.sample_rate / self.output_stride

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary (inverse of :meth:`from_json`)."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SimulationSettings:
        """The settings written by :meth:`to_json`.

        Raises:
            InvalidParameterError: an unknown setting, or a value the settings refuse.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidParameterError(
                "simulation settings", unknown, f"unknown settings; valid: {sorted(known)}"
            )
        values = dict(data)
        noise = values.get("noise")
        if noise is not None:
            values["noise"] = MeasurementNoise(**noise)
        camera = values.get("camera")
        if camera is not None:
            values["camera"] = Camera(**camera)
        return cls(**values)
