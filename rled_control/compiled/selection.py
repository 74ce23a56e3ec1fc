"""Which code computes a run: the compiled kernel when it can, the Python path otherwise.

:func:`choose_backend` is what :func:`rled_control.simulation.run.run_closed_loop` asks before a
run. With :attr:`SimulationSettings.backend
<rled_control.integration.settings.SimulationSettings.backend>` ``"auto"`` it takes the compiled
loop when all of these hold, and otherwise the Python path,
with the first reason that failed in the run's :class:`~rled_control.results.record.BackendRecord`:

1. every simulation setting is one the compiled loops implement (a setting added to
   :class:`~rled_control.integration.settings.SimulationSettings` later is refused until they do);
2. the kernel describes the plant and the controller (:mod:`rled_control.compiled.describe`);
3. the kernel builds or loads (:mod:`rled_control.compiled.build`);
4. its measurement, plant derivative, controller step and update agree with the Python ones on
   seeded probe states (:meth:`CompiledLoop.check_against`).

In sampled mode the integrators are the same in both paths (the same RK4 and Euler
updates), so the paths give the same trajectories to round-off. In continuous mode a compiled
run integrates in the kernel (:mod:`rled_control.compiled.integrate`, SciPy's BDF in C++) when
the method is BDF, Radau or LSODA and ``integrator`` is not ``scipy``: it agrees with SciPy's
solver at the tolerance, not to the bit. With ``integrator: scipy`` it runs SciPy's solver on
the kernel's right-hand side, and agrees with the Python path within the adaptive solver's own
amplification of round-off (docs/DESIGN.md section 10). The record's
:attr:`BackendRecord.integrator` says which integrated the run.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from rled_control.compiled.build import load_kernel
from rled_control.compiled.describe import NotCompiledError, describe_loop
from rled_control.compiled.integrate import integrates_in_kernel
from rled_control.compiled.loop import CompiledLoop
from rled_control.controllers.base import Controller
from rled_control.errors import CompiledBackendUnavailableError
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.results.record import BackendRecord

__all__ = ["COMPILED_SETTINGS", "BackendChoice", "choose_backend"]

#: The simulation settings the compiled loops implement (any value).
COMPILED_SETTINGS = frozenset(
    {
        "mode",
        "method",
        "rtol",
        "atol",
        "max_step",
        "sample_rate",
        "substeps",
        "output_rate",
        "noise",
        "max_state",
        "max_joint_velocity",
        "max_evaluations_per_second",
        "max_wall_time",
        "backend",
        "integrator",
    }
)


@dataclass(frozen=True)
class BackendChoice:
    """The code that computes a run.

    Attributes:
        record: its name and the reason, for the run's record.
        loop: the compiled loop, or ``None`` for the Python path.
    """

    record: BackendRecord
    loop: CompiledLoop | None


def _unsupported_setting(settings: SimulationSettings) -> str | None:
    for item in fields(settings):
        if item.name not in COMPILED_SETTINGS and getattr(settings, item.name) != item.default:
            return f"the simulation setting {item.name} = {getattr(settings, item.name)!r}"
    return None


def _integrator(settings: SimulationSettings, compiled: bool) -> str | None:
    """The record's name of what integrates a continuous run (None in sampled mode)."""
    if settings.mode != "continuous":
        return None
    if compiled and integrates_in_kernel(settings):
        return "kernel BDF"
    return f"scipy {settings.method}"


def choose_backend(
    plant: RLEDPlant, controller: Controller, settings: SimulationSettings
) -> BackendChoice:
    """The compiled loop for this run when it can compute it, else the Python path.

    Raises:
        CompiledBackendUnavailableError: ``settings.backend`` or ``settings.integrator`` is
            ``"compiled"`` and the compiled loop cannot run (the reason says why).
    """
    if settings.backend == "python":
        return BackendChoice(
            BackendRecord("python", "requested (backend: python)", _integrator(settings, False)),
            None,
        )
    try:
        unsupported = _unsupported_setting(settings)
        if unsupported is not None:
            raise NotCompiledError(f"{unsupported} is not compiled")
        description = describe_loop(plant, controller)
        module, build = load_kernel()
        loop = CompiledLoop(module, description)
        agreement = loop.check_against(plant, controller)
    except (NotCompiledError, CompiledBackendUnavailableError) as error:
        if settings.backend == "compiled" or (
            settings.integrator == "compiled" and settings.mode == "continuous"
        ):
            raise CompiledBackendUnavailableError(error.reason) from None
        return BackendChoice(
            BackendRecord("python", f"not compiled: {error.reason}", _integrator(settings, False)),
            None,
        )
    origin = (
        f"loaded from {build.library.parent}"
        if build.from_cache
        else f"compiled on first use in {build.compile_seconds:.1f} s into {build.library.parent}"
    )
    reason = f"kernel {origin}; self-test agreement {agreement:.1e} (relative)"
    return BackendChoice(BackendRecord("compiled", reason, _integrator(settings, True)), loop)
