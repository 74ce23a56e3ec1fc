"""The bases of a sweep: the scenarios its axes vary.

A base is a scenario file (:class:`ConfigBase`), a scenario given inline or as a ``Scenario``
object (:class:`ScenarioBase`), or an arm completed by the rules of
:func:`rled_control.design.from_arm.scenario_from_arm` (:class:`ArmBase`). In YAML the keys say
which: ``config``, ``scenario``, or ``robot``/``urdf``. Each base's ``label`` is its value in the
table's ``base`` column.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import Discriminator, Field, Tag, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from rled_control.config.values import absolute_path, absolute_paths
from rled_control.errors import ConfigError
from rled_control.sweep.fields import SpecSection


class ConfigBase(SpecSection):
    """A base scenario from a scenario YAML file.

    Attributes:
        config: the file; relative to the spec file's folder.
        name: the ``base`` column's value (default: the file's stem).
    """

    config: Path
    name: str | None = None

    _absolute_config = field_validator("config", mode="before")(absolute_path)

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        return self.name or self.config.stem


class ScenarioBase(SpecSection):
    """A base scenario given inline (YAML mapping) or, in Python, as a ``Scenario``.

    Attributes:
        scenario: the scenario's data (``Scenario.model_dump(mode="json")``).
        name: the ``base`` column's value (default: the scenario's name).
    """

    scenario: dict[str, Any]
    name: str | None = None

    @field_validator("scenario", mode="before")
    @classmethod
    def _scenario_data(cls, value: Any, info: ValidationInfo) -> Any:
        from rled_control.scenario import Scenario

        if isinstance(value, Scenario):
            return value.model_dump(mode="json")
        if not isinstance(value, Mapping):
            raise PydanticCustomError("scenario_type", "expected a scenario mapping")
        base_dir = (info.context or {}).get("base_dir")
        try:
            return Scenario.from_dict(dict(value), base_dir=base_dir).model_dump(mode="json")
        except ConfigError as error:
            raise PydanticCustomError(
                "scenario", "{message}", {"message": str(error), "subpath": "." + error.path}
            ) from None

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        return self.name or str(self.scenario.get("name") or "scenario")


class ArmBase(SpecSection):
    """A base scenario for any arm, by the rules of :func:`~.design.from_arm.scenario_from_arm`.

    Attributes:
        robot: an ``example-robot-data`` robot (or ``urdf``).
        urdf: a URDF file (or ``robot``); relative to the spec file's folder.
        tip: the tip frame.
        target: X_d, one value per task axis (not needed with ``targets``).  # [m]
        task_axes: the task axes, e.g. ``"xy"``.
        gravity: gravity in the base frame.  # [m/s²]
        q0: the start joint positions (default: the builder's rule).  # [rad] or [m]
        locked_joints: joint → the value it is locked at (``rled-control run --lock``; the
            joints off the chain are locked at 0 anyway).  # [rad] or [m]
        package_dirs: with ``urdf``, folders of ``package://`` meshes
            (``--package-dir``); relative to the spec file's folder.
        name: the ``base`` column's value (default: ``<robot>_<tip>``).
        composite: the composite kinematic term with Γ by its rule (the builder's default);
            ``false``: Γ = 0, the paper's law (12) (``rled-control run --no-composite``).
        path: the reference path planned on the believed model (the builder's default);
            ``false``: none (``rled-control run --no-path``).
    """

    robot: str | None = None
    urdf: Path | None = None
    tip: str
    target: tuple[float, ...] | None = None
    task_axes: str = "xyz"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    q0: tuple[float, ...] | None = None
    locked_joints: dict[str, float] = Field(default_factory=dict)
    package_dirs: tuple[Path, ...] = ()
    name: str | None = None
    composite: bool = True
    path: bool = True

    _absolute_urdf = field_validator("urdf", mode="before")(absolute_path)
    _absolute_package_dirs = field_validator("package_dirs", mode="before")(absolute_paths)

    @model_validator(mode="after")
    def _one_source(self) -> ArmBase:
        if (self.robot is None) == (self.urdf is None):
            raise PydanticCustomError(
                "arm_source", "give exactly one of 'robot' (example-robot-data) or 'urdf'"
            )
        if self.robot is not None and self.package_dirs:
            raise PydanticCustomError(
                "arm_source",
                "package_dirs apply to a urdf; an example-robot-data robot brings its meshes",
            )
        return self

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        source = self.robot if self.robot is not None else Path(str(self.urdf)).stem
        return self.name or f"{source}_{self.tip}"


#: The tag of each kind of base (pydantic's discriminator; error paths leave it out).
BASE_TAGS = {"config-base": ConfigBase, "scenario-base": ScenarioBase, "arm-base": ArmBase}


def base_kind(value: Any) -> str | None:
    """The tag of a base given as data or as an object (``None``: not a base)."""
    for tag, kind in BASE_TAGS.items():
        if isinstance(value, kind):
            return tag
    if isinstance(value, Mapping):
        if "config" in value:
            return "config-base"
        if "scenario" in value:
            return "scenario-base"
        if "robot" in value or "urdf" in value:
            return "arm-base"
    return None


#: One base: a scenario file, an inline scenario, or an arm.
Base = Annotated[
    Annotated[ConfigBase, Tag("config-base")]
    | Annotated[ScenarioBase, Tag("scenario-base")]
    | Annotated[ArmBase, Tag("arm-base")],
    Discriminator(
        base_kind,
        custom_error_type="base_kind",
        custom_error_message=(
            "a base is {config: FILE}, {scenario: {...}} or {robot: NAME | urdf: FILE, "
            "tip: FRAME, target: [...]}"
        ),
    ),
]
