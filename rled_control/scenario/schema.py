r"""The scenario schema: :class:`Scenario`, the immutable pydantic model of a scenario YAML file.

A :class:`Scenario` names the *true* system (the arm's URDF, its motors and damping, paper
eqs. 4-5: :mod:`~rled_control.scenario.true_system`), the controller with its own sections
(``controller: {type: spid, gains: ..., estimates: ..., bounds: ..., saturation: ...}``; each
type's section is registered in :mod:`rled_control.config.registry` and validated here by
:data:`ControllerSection`), the initial state (:mod:`~rled_control.scenario.initial_state`),
the task-space target :math:`X_d`, and how to integrate
(:mod:`~rled_control.scenario.simulation_config`). The sections' classes are re-exported here.
Validation here is structural (keys, types, signs); what depends on the arm is checked by
:mod:`rled_control.scenario.resolution`.

The entry points :meth:`Scenario.from_yaml_text`, :meth:`Scenario.from_dict` and
:meth:`Scenario.resolve` are the public face of the later stages
(:mod:`~rled_control.scenario.loading`, :mod:`~rled_control.scenario.resolution`); each
imports its stage when called, so this module imports none of them and the package's modules
import one way. A scenario for an arm without a config file is
:func:`rled_control.design.from_arm.scenario_from_arm` (``rled_control.scenario_from_arm``):
the design rules import the scenario package, never the reverse; :meth:`Scenario.from_arm`,
its former name here, is deprecated and its import of the builder is the one upward import
left, inside the method.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, get_args

import yaml
from pydantic import (
    BaseModel,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationInfo,
    field_validator,
)

from rled_control.config.registry import (
    DEFAULT_CONTROLLER,
    ControllerConfig,
    UnknownControllerError,
    controller_type,
)
from rled_control.config.values import (
    ConfigSection,
    Damping,
    PositiveReal,
    Vector,
    config_value_error,
    show,
)
from rled_control.integration.settings import MIN_HORIZON
from rled_control.scenario.initial_state import IKBranch, InitialStateConfig
from rled_control.scenario.plant_section import PlantConfig
from rled_control.scenario.simulation_config import CameraConfig, NoiseConfig, SimulationConfig
from rled_control.scenario.true_system import (
    ACTUATOR_FIELDS,
    ActuatorsConfig,
    JointLimitsConfig,
    RobotConfig,
)

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.plant.actuators import Actuators
    from rled_control.scenario.resolution import ResolvedScenario

__all__ = [
    "ACTUATOR_FIELDS",
    "ActuatorsConfig",
    "CameraConfig",
    "ControllerSection",
    "IKBranch",
    "InitialStateConfig",
    "JointLimitsConfig",
    "NoiseConfig",
    "RobotConfig",
    "Scenario",
    "SimulationConfig",
    "section_at",
]

#: The dumper of :meth:`Scenario.to_yaml`: PyYAML's safe dumper with libyaml's emitter when
#: PyYAML was built with it (the same text, 10-20 times faster: the record of every run holds
#: its scenario's YAML), else the pure-Python one.
YAML_DUMPER: type = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _controller_section(value: Any, info: ValidationInfo) -> ControllerConfig:
    """Validate ``controller: {type: NAME, ...}`` with the section registered for NAME."""
    if isinstance(value, ControllerConfig):
        name = value.type
    elif isinstance(value, dict):
        name = value.get("type", DEFAULT_CONTROLLER)
    else:
        raise config_value_error(
            "controller_type",
            f"expected a mapping {{type: NAME, ...}} (the controller and its sections), got "
            f"{show(value)}",
        )
    try:
        entry = controller_type(name) if isinstance(name, str) else None
    except UnknownControllerError as error:
        raise config_value_error("controller_type", str(error), ".type") from None
    if entry is None:
        raise config_value_error(
            "controller_type", f"expected a controller name, got {show(name)}", ".type"
        )
    if isinstance(value, ControllerConfig):
        if not isinstance(value, entry.section):
            raise config_value_error(
                "controller_type", f"a {name!r} controller needs a {entry.section.__name__}"
            )
        return value
    return entry.section.model_validate({**value, "type": name}, context=info.context)


#: ``controller:``, validated by the registered type's own section (see :func:`section_at`).
ControllerSection = Annotated[
    ControllerConfig,
    PlainValidator(_controller_section),
    PlainSerializer(lambda section: section.model_dump(mode="json"), return_type=Any),
]


class Scenario(ConfigSection):
    """One closed-loop simulation: true system, controller, initial state and target.

    Attributes:
        name: a short name (used for output folders and titles).
        description: free text.
        robot: the true arm.
        actuators: the true motors.
        damping: the true viscous damping B.  # [N·m·s/rad]
        joint_limits: hard stops at the URDF's joint limits (on unless switched off).
        controller: the controller and its own sections, ``{type: NAME, ...}``; for the
            default ``spid``: gains, initial estimates, projection bounds, saturated function
            (:class:`rled_control.controllers.spid.config.SPIDConfig`). A YAML file may instead give
            those four SP-ID sections at the top level (the form before ``controller:``).
        initial_state: q(0) or X(0).
        target: the task-space set point X_d.  # [m]
        horizon: simulated duration, at least
            :data:`~rled_control.integration.settings.MIN_HORIZON`.  # [s]
        simulation: integration settings.
        plant: which engine computes the true plant (``None``: Pinocchio's RLED plant;
            :mod:`rled_control.scenario.plant_section`).
    """

    name: str | None = None
    description: str | None = None
    robot: RobotConfig
    actuators: ActuatorsConfig
    damping: Damping  # [N·m·s/rad]
    joint_limits: JointLimitsConfig = Field(default_factory=JointLimitsConfig)
    controller: ControllerSection
    initial_state: InitialStateConfig
    target: Vector  # [m]
    horizon: PositiveReal  # [s]
    simulation: SimulationConfig = Field(default_factory=SimulationConfig)
    plant: PlantConfig | None = None

    @field_validator("horizon")
    @classmethod
    def _long_enough(cls, value: float) -> float:
        if value < MIN_HORIZON:
            raise config_value_error(
                "horizon", f"must be at least {MIN_HORIZON:g} s (MIN_HORIZON), got {value:g}"
            )
        return value

    # ------------------------------------------------------- from an arm (deprecated)
    @classmethod
    def from_arm(
        cls,
        arm: ArmModel,
        target: Sequence[float],
        *,
        q0: Sequence[float] | None = None,
        kinematic_error: float = 0.0,
        actuator_error: float = 0.0,
        seed: int = 0,
        actuators: Actuators | None = None,
        damping: Sequence[float] | None = None,
        horizon: float | None = None,
        mode: str = "continuous",
        composite: bool = True,
        name: str | None = None,
        example_robot_data: str | None = None,
        controller: str = "spid",
        path: bool = True,
        allow_start_collision: bool = False,
        planning_budget: float | None = None,
    ) -> Scenario:
        """Deprecated: use :func:`rled_control.scenario_from_arm`, the same function.

        ``rled_control.scenario_from_arm`` (:func:`rled_control.design.from_arm.scenario_from_arm`,
        which documents the arguments) builds a complete scenario for ``arm`` without a config
        file by the default rules; this classmethod warns and calls it with the same arguments.
        It moved because the design rules import the scenario package and the scenario schema
        must not import them back.
        """
        warnings.warn(
            "Scenario.from_arm is deprecated; use rled_control.scenario_from_arm (from "
            "rled_control.design.from_arm), which takes the same arguments",
            DeprecationWarning,
            stacklevel=2,
        )
        # the one upward import of the scenario package, kept for this deprecated name only
        from rled_control.design.from_arm import scenario_from_arm

        return scenario_from_arm(
            arm,
            target,
            q0=q0,
            kinematic_error=kinematic_error,
            actuator_error=actuator_error,
            seed=seed,
            actuators=actuators,
            damping=damping,
            horizon=horizon,
            mode=mode,
            composite=composite,
            name=name,
            example_robot_data=example_robot_data,
            controller=controller,
            path=path,
            allow_start_collision=allow_start_collision,
            planning_budget=planning_budget,
        )

    # ------------------------------------------------------------------ entry points
    @classmethod
    def from_yaml_text(
        cls,
        text: str,
        *,
        base_dir: str | os.PathLike[str] | None = None,
        source: str | None = None,
    ) -> Scenario:
        """Parse and validate a scenario from YAML text (structure only, no model loaded).

        Args:
            text: the YAML document.
            base_dir: folder that relative paths are relative to (default: the current one).
            source: name of the text's origin (a file name) for error messages.

        Raises:
            ConfigError: malformed YAML, an unknown key, a wrong type or a bad value;
                ``error.path`` names the key.
        """
        from rled_control.scenario.loading import scenario_from_yaml_text

        return scenario_from_yaml_text(text, base_dir=base_dir, source=source)

    @classmethod
    def from_dict(
        cls,
        data: Any,
        *,
        base_dir: str | os.PathLike[str] | None = None,
        source: str | None = None,
    ) -> Scenario:
        """Validate a scenario from plain data (as parsed from YAML or JSON).

        Raises:
            ConfigError: an unknown key, a wrong type or a bad value (``error.path``).
        """
        from rled_control.scenario.loading import scenario_from_data

        return scenario_from_data(data, base_dir=base_dir, source=source)

    def with_values(self, values: Mapping[str, Any]) -> Scenario:
        """The scenario with fields set by path, validated: ``{"controller.gains.alpha": 10}``.

        The paths of the sweeps (:mod:`rled_control.scenario.paths`); see
        :func:`rled_control.scenario.paths.with_values`.

        Raises:
            ScenarioPathError: a malformed path, or one that cannot be followed.
            ConfigError: the changed scenario is invalid (the error names the path).
        """
        from rled_control.scenario.paths import with_values

        return with_values(self, values)

    def to_yaml(self, *, base_dir: str | os.PathLike[str] | None = None) -> str:
        """The scenario as YAML text that :meth:`from_yaml_text` reads back to an equal one.

        Args:
            base_dir: if given, file paths are written relative to this folder (pass the
                folder the text will be saved in); otherwise they are absolute.
        """
        data = self.model_dump(mode="json")
        if data.get("plant") is None:  # the default engine: the text of a scenario without one
            data.pop("plant", None)
        if base_dir is not None:
            base = Path(base_dir).resolve()
            robot = data["robot"]
            if robot.get("urdf") is not None:
                robot["urdf"] = os.path.relpath(robot["urdf"], base)
            robot["package_dirs"] = [os.path.relpath(p, base) for p in robot["package_dirs"]]
        return yaml.dump(
            data,
            Dumper=YAML_DUMPER,
            sort_keys=False,
            default_flow_style=None,
            allow_unicode=True,
        )

    def resolve(self, *, source: str | None = None) -> ResolvedScenario:
        """Load the true arm and the regressor; check and convert every value against them.

        Args:
            source: name of the config file, for error messages.

        Raises:
            ConfigError: a wrong vector length, an unknown parameter or joint name, bounds
                that do not contain the initial estimate, an unreachable X0 or target, ...
        """
        from rled_control.scenario.resolution import resolve_scenario

        return resolve_scenario(self, source)


def section_at(loc: Sequence[str | int], data: Any) -> type[BaseModel] | None:
    """The section class reached by following the error location ``loc`` from :class:`Scenario`.

    ``data`` is the validated input: the ``controller`` key's class is the one registered for
    its ``type``.
    """
    current: type[BaseModel] | None = Scenario
    node = data
    for part in loc:
        node = node.get(part) if isinstance(node, dict) and isinstance(part, str) else None
        if isinstance(part, int) or current is None:
            continue
        field = current.model_fields.get(part)
        if field is None:
            return None
        current = _section_type(field.annotation)
        if current is ControllerConfig:
            name = node.get("type", DEFAULT_CONTROLLER) if isinstance(node, dict) else None
            try:
                current = controller_type(name).section if isinstance(name, str) else None
            except UnknownControllerError:
                current = None
    return current


def _section_type(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for argument in get_args(annotation):
        found = _section_type(argument)
        if found is not None:
            return found
    return None
