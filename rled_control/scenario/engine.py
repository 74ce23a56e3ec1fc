"""The plant engine of a scenario (``plant.engine``): checked against the arm, then built.

:func:`engine_plant` returns the function that builds a resolved scenario's true plant: the RLED
plant on Pinocchio by default, :class:`~rled_control.plant.mujoco_plant.MuJoCoPlant` for
``plant.engine: mujoco``. What the MuJoCo engine cannot do is refused here with its path: the
continuous mode (``simulation.mode``), the compiled backend (``simulation.backend``), a
non-diagonal damping, a step longer than the controller's period (``plant.timestep``), an
effect's vector of the wrong length (``plant.effects...``), and ``mujoco`` not installed
(``plant.engine``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import ConfigError, InvalidParameterError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.plant.actuators import Actuators
    from rled_control.plant.joint_stops import JointStops
    from rled_control.plant.rled_plant import RLEDPlant
    from rled_control.scenario.schema import Scenario

__all__ = ["ENGINES", "engine_plant", "with_engine"]

#: the plant engines a scenario may name
ENGINES = ("pinocchio", "mujoco")


def with_engine(data: dict[str, Any], engine: str) -> dict[str, Any]:
    """Scenario data with ``plant.engine`` set (``--engine`` on the command line).

    For ``mujoco`` a continuous-mode scenario is switched to ``simulation.mode: sampled`` (the
    only mode of that engine), as ``--mode sampled`` would.
    """
    result = dict(data)
    plant = dict(result.get("plant") or {})
    plant["engine"] = engine
    result["plant"] = plant
    if engine == "mujoco":
        simulation = dict(result.get("simulation") or {})
        simulation["mode"] = "sampled"
        result["simulation"] = simulation
    return result


def engine_plant(
    scenario: Scenario,
    arm: ArmModel,
    actuators: Actuators,
    damping: np.ndarray,
    stops: JointStops | None,
    source: str | None = None,
) -> Callable[[], RLEDPlant] | None:
    """The builder of the scenario's true plant, after checking its engine settings.

    ``None`` for the Pinocchio plant: :meth:`ResolvedScenario.plant
    <rled_control.scenario.resolution.ResolvedScenario.plant>` builds it from its own fields,
    so a resolved scenario whose motors or damping are replaced
    (``dataclasses.replace(resolved, actuators=...)``) simulates those.

    Raises:
        ConfigError: an engine setting the engine cannot take (module docstring), by path.
    """
    section = scenario.plant
    if section is None or section.engine == "pinocchio":
        return None
    from rled_control.plant.mujoco_model import MotorEffects, MuJoCoUnavailableError, import_mujoco
    from rled_control.plant.mujoco_plant import DEFAULT_TIMESTEP, MuJoCoPlant

    def fail(path: str, message: str) -> ConfigError:
        return ConfigError(path, message, source)

    simulation = scenario.simulation
    if simulation.mode != "sampled":
        raise fail(
            "simulation.mode",
            "the mujoco engine runs in sampled mode only (MuJoCo steps its own plant with its "
            "own integrator and contact solver between controller samples, which is no "
            "right-hand side for an ODE solver): set simulation.mode: sampled",
        )
    if simulation.backend == "compiled":
        raise fail(
            "simulation.backend",
            "the compiled kernel holds the Pinocchio plant only: use auto or python with "
            "plant.engine: mujoco",
        )
    try:
        import_mujoco()
    except MuJoCoUnavailableError as error:
        raise fail("plant.engine", str(error)) from None
    b = np.asarray(damping, dtype=float)
    if b.ndim == 2:
        if np.any(b - np.diag(np.diag(b))):
            raise fail(
                "damping",
                "the mujoco engine needs a diagonal B (MuJoCo's joint damping is per joint)",
            )
        b = np.diag(b).copy()
    timestep = DEFAULT_TIMESTEP if section.timestep is None else section.timestep
    period = 1.0 / simulation.sample_rate
    if timestep > period * (1 + 1e-12):
        raise fail(
            "plant.timestep",
            f"{timestep:g} s is longer than the controller's period 1/sample_rate = {period:g} s; "
            "MuJoCo steps at most that long between samples",
        )
    values = {} if section.effects is None else section.effects.model_dump()
    try:
        effects = MotorEffects.from_values(values, arm.n)
    except InvalidParameterError as error:
        raise fail(f"plant.{error.name}", error.requirement) from None
    ignored: tuple[tuple[str, str], ...] = ()
    contacts = True if section.contacts is None else section.contacts
    if contacts and arm.urdf.links_with_collision:
        from rled_control.arm.collision import always_colliding_pairs

        ignored = always_colliding_pairs(arm)
    options: dict[str, Any] = {
        "limits": stops is not None,
        "contacts": contacts,
        "timestep": timestep,
        "integrator": section.integrator or "RK4",
        "effects": effects,
        "ignored_pairs": ignored,
    }
    try:
        MuJoCoPlant(arm, actuators, b, **options)  # compiles once here: errors by path
    except InvalidParameterError as error:
        raise fail(f"plant.{error.name}", error.requirement) from None
    return lambda: MuJoCoPlant(arm, actuators, b, **options)
