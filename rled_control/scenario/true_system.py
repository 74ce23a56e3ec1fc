"""The true system's sections of a scenario: ``robot``, ``actuators`` and ``joint_limits``.

What the plant is and the controller never reads (paper eqs. 4-5): the arm (a URDF file or an
``example-robot-data`` robot, its tip and task axes, gravity, locked joints), its motors and
what happens at its joint limits. The true damping is a per-joint value
(:data:`~rled_control.config.values.Damping`) of :class:`~rled_control.scenario.schema.Scenario`.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, field_validator, model_validator

from rled_control.config.values import (
    ConfigSection,
    PositiveReal,
    PositiveVector,
    Real,
    Vector,
    absolute_path,
    absolute_paths,
    config_value_error,
)

__all__ = ["ACTUATOR_FIELDS", "ActuatorsConfig", "JointLimitsConfig", "RobotConfig"]


class RobotConfig(ConfigSection):
    """The true arm: a URDF file or an ``example-robot-data`` robot, and its task map.

    Attributes:
        urdf: URDF file; a relative path is relative to the config file's folder.
        example_robot_data: name of an ``example-robot-data`` robot (instead of ``urdf``).
        tip: the task point's frame (a URDF link or joint).
        task_axes: world axes of the task coordinates X, e.g. ``"xy"``; all three by
            default (a position task for an arm with at least three joints).
        gravity: gravity in the base frame; by default 9.81 m/s² along −z, the URDF
            convention of a base standing upright (the paper's planar robot moves in a
            vertical x-y plane and gives ``[0, -9.81, 0]``).  # [m/s²]
        package_dirs: folders holding ``package://`` meshes (visualisation only).
        locked_joints: URDF joint → value at which it is locked.  # [rad] or [m]
    """

    urdf: Path | None = None
    example_robot_data: str | None = None
    tip: str
    task_axes: str = "xyz"
    gravity: Vector = (0.0, 0.0, -9.81)  # [m/s²]
    package_dirs: tuple[Path, ...] = ()
    locked_joints: dict[str, Real] = Field(default_factory=dict)

    _absolute_urdf = field_validator("urdf", mode="before")(absolute_path)
    _absolute_package_dirs = field_validator("package_dirs", mode="before")(absolute_paths)

    @field_validator("gravity")
    @classmethod
    def _three_components(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if len(value) != 3:
            raise config_value_error(
                "shape", f"expected 3 values (x, y, z) [m/s²], got {len(value)}"
            )
        return value

    @model_validator(mode="after")
    def _one_source(self) -> RobotConfig:
        if (self.urdf is None) == (self.example_robot_data is None):
            raise config_value_error(
                "robot_source",
                "give exactly one of 'urdf' (a file) or 'example_robot_data' (a robot name)",
            )
        return self


#: YAML key of ``actuators`` → the field of :class:`~rled_control.plant.actuators.Actuators`: the
#: true motor constants have the paper's symbols in YAML and whole words in the code.
ACTUATOR_FIELDS: dict[str, str] = {
    "L": "inductance",
    "R": "resistance",
    "K_E": "back_emf",
    "K_N": "torque_constant",
}


class ActuatorsConfig(ConfigSection):
    """The true motors (paper eq. 5), unknown to the controller.

    Attributes:
        L: armature inductances.  # [H]
        R: armature resistances.  # [Ω]
        K_E: back-EMF constants.  # [V·s/rad]
        K_N: torque constants.  # [N·m/A]
        voltage_limit: symmetric voltage bound (the supply), or ``None`` for none; the plant
            clips u to it.  # [V]
        rated_current: the motors' current rating, or ``None``; the summary reports a run
            whose current exceeds it (it is a rating, not a limit the plant enforces).  # [A]
    """

    L: PositiveVector  # [H]
    R: PositiveVector  # [Ω]
    K_E: PositiveVector  # [V·s/rad]
    K_N: PositiveVector  # [N·m/A]
    voltage_limit: PositiveVector | None = None  # [V]
    rated_current: PositiveVector | None = None  # [A]


class JointLimitsConfig(ConfigSection):
    """What the plant does at the URDF's joint position limits.

    Attributes:
        stops: hard stops at the limits (:mod:`rled_control.plant.joint_stops`), on by default
            wherever the URDF gives limits; ``false`` is the paper's unlimited model (the
            paper configs say so).
        stop_frequency: the stops' largest natural frequency, at each joint's lightest
            effective inertia (:meth:`JointStops.from_arm
            <rled_control.plant.joint_stops.JointStops.from_arm>`).  # [rad/s]
    """

    stops: bool = True
    stop_frequency: PositiveReal = 400.0  # [rad/s]
