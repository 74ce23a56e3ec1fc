"""The ``plant`` section of a scenario: which engine computes the truth, and its settings.

``plant: {engine: pinocchio}`` (the default, also when the section is absent) is the RLED plant
of :mod:`rled_control.plant.rled_plant`; ``engine: mujoco`` is
:class:`~rled_control.plant.mujoco_plant.MuJoCoPlant` with its own ``timestep``,
``integrator``, ``contacts`` and the unmodelled motor ``effects`` (each off unless given).
The MuJoCo settings given with ``engine: pinocchio`` are refused with their path.
"""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from rled_control.config.values import (
    ConfigSection,
    NonNegativeVector,
    PositiveReal,
    PositiveVector,
    Real,
    RealVector,
    config_value_error,
)
from rled_control.plant.mujoco_model import (
    AMBIENT_TEMPERATURE,
    COPPER_TEMPERATURE_COEFFICIENT,
    REFERENCE_TEMPERATURE,
)

__all__ = [
    "CoggingConfig",
    "EffectsConfig",
    "LuGreConfig",
    "PlantConfig",
    "ThermalConfig",
]


class CoggingConfig(ConfigSection):
    """Cogging torque ``amplitude sin(poles θ + phase)``, θ the motor angle.

    Attributes:
        amplitude: at the motor shaft, per joint or one for all.  # [N·m]
        poles: periods per motor turn (integers).
        phase: per joint or one for all.  # [rad]
    """

    amplitude: PositiveVector  # [N·m]
    poles: PositiveVector
    phase: RealVector = 0.0  # [rad]


class ThermalConfig(ConfigSection):
    """Winding temperature: R(T) = R (1 + coefficient (T − reference)), starting at ambient.

    Attributes:
        resistance: thermal resistance winding to ambient.  # [K/W]
        capacitance: thermal capacitance of the winding.  # [J/K]
        coefficient: temperature coefficient of the resistance; default copper's
            (:data:`~rled_control.plant.mujoco_model.COPPER_TEMPERATURE_COEFFICIENT`).  # [1/K]
        reference: the temperature at which R is ``actuators.R`` (default 25).  # [°C]
        ambient: the ambient and initial temperature (default 25).  # [°C]
    """

    resistance: PositiveVector  # [K/W]
    capacitance: PositiveVector  # [J/K]
    coefficient: PositiveVector = COPPER_TEMPERATURE_COEFFICIENT  # [1/K]
    reference: Real = REFERENCE_TEMPERATURE  # [°C]
    ambient: Real = AMBIENT_TEMPERATURE  # [°C]


class LuGreConfig(ConfigSection):
    """LuGre friction on the motor shaft.

    Attributes:
        stiffness: bristle stiffness σ₀.  # [N·m/rad]
        damping: bristle damping σ₁.  # [N·m·s/rad]
        coulomb: Coulomb friction.  # [N·m]
        static: breakaway friction (>= coulomb).  # [N·m]
        stribeck: Stribeck velocity.  # [rad/s]
    """

    stiffness: PositiveVector  # [N·m/rad]
    damping: NonNegativeVector = 0.0  # [N·m·s/rad]
    coulomb: NonNegativeVector  # [N·m]
    static: NonNegativeVector  # [N·m]
    stribeck: PositiveVector  # [rad/s]


class EffectsConfig(ConfigSection):
    """The motor effects the RLED model leaves out (MuJoCo engine only), each off unless given.

    Attributes:
        cogging: cogging torque.
        thermal: thermal resistance drift.
        lugre: LuGre friction.
        armature: rotor inertia at the motor shaft (reflected as gear_ratio² × it).  # [kg·m²]
        gear_ratio: motor turns per joint turn; the scenario's motor constants stay the
            joint-side ones, the ratio sets the side the other effects act on.
    """

    cogging: CoggingConfig | None = None
    thermal: ThermalConfig | None = None
    lugre: LuGreConfig | None = None
    armature: PositiveVector | None = None  # [kg·m²]
    gear_ratio: PositiveVector | None = None


class PlantConfig(ConfigSection):
    """Which engine computes the true plant.

    Attributes:
        engine: ``pinocchio`` (the RLED plant, every mode) or ``mujoco`` (sampled mode only).
        timestep: MuJoCo's step (default 1e-4 s; at most the controller's period).  # [s]
        integrator: MuJoCo's integrator (default RK4).
        contacts: self-contact from the URDF's collision geometry (MuJoCo; default on).
        effects: unmodelled motor effects (MuJoCo).
    """

    engine: Literal["pinocchio", "mujoco"] = "pinocchio"
    timestep: PositiveReal | None = None  # [s]
    integrator: Literal["Euler", "RK4", "implicit", "implicitfast"] | None = None
    contacts: bool | None = None
    effects: EffectsConfig | None = None

    @model_validator(mode="after")
    def _engine_settings(self) -> PlantConfig:
        if self.engine == "pinocchio":
            for name in ("timestep", "integrator", "contacts", "effects"):
                if getattr(self, name) is not None:
                    raise config_value_error(
                        "engine_setting",
                        f"is a setting of the mujoco engine; this scenario's plant.engine is "
                        f"pinocchio (set plant.engine: mujoco, or remove plant.{name})",
                        f".{name}",
                    )
        return self
