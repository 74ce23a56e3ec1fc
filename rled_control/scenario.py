r"""Scenarios: a validated YAML description of one closed-loop SP-ID simulation.

A scenario names the *true* system (the arm's URDF, its motors and damping, paper eqs. 4-5),
what the controller initially *believes* (the estimates :math:`\hat\theta_J, \hat L, \hat R,
\hat K_E, \hat K_N, \hat K'_N` of eqs. 9-15 and 36-40), the projection bounds, the gains, the
saturation function, the initial state, the task-space target :math:`X_d`, and how to
integrate. Loading is in two stages:

1. :func:`load_scenario` / :meth:`Scenario.from_yaml_text` parse the YAML and validate its
   structure with pydantic (unknown keys, types, signs). Every error is a
   :class:`~rled_control.errors.ConfigError` whose ``path`` names the offending key
   (``gains.K_v[1]``).
2. :meth:`Scenario.resolve` loads the arm and the kinematic regressor and checks everything
   that depends on them: vector lengths (``gains.K_v: expected 2 values (one per joint),
   got 3``), parameter names, bounds that contain the initial estimates, and that the initial
   position and the target are reachable (inverse kinematics on the *true* model).
   :func:`load_scenario` runs this stage too, so a scenario it returns can be simulated.

:func:`simulate` builds the plant and the controller from a scenario and runs the closed loop.
Paths in a config file are relative to the file's folder; a loaded scenario holds them
absolute, so ``Scenario.from_yaml_text(scenario.to_yaml()) == scenario``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, get_args

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from rled_control.errors import ConfigError, RLEDControlError
from rled_control.ik import inverse_kinematics

if TYPE_CHECKING:
    from rled_control.actuators import Actuators
    from rled_control.controllers.spid import (
        SPIDBounds,
        SPIDController,
        SPIDEstimates,
        SPIDGains,
    )
    from rled_control.kinematics import KinematicRegressor
    from rled_control.model import ArmModel
    from rled_control.plant import RLEDPlant
    from rled_control.result import SimulationResult
    from rled_control.saturation import SaturationFunction

__all__ = [
    "ActuatorsConfig",
    "BoundsConfig",
    "EstimatesConfig",
    "GainsConfig",
    "IKBranch",
    "InitialStateConfig",
    "NoiseConfig",
    "ResolvedScenario",
    "RobotConfig",
    "SaturationConfig",
    "Scenario",
    "SimulationConfig",
    "load_scenario",
    "scenario_metadata",
    "simulate",
]

Array = np.ndarray

# ---------------------------------------------------------------------------- value types
#
# Numbers, vectors and mappings are validated by hand (PlainValidator) rather than through
# pydantic unions, so an error names the key and the element (``[2]``, ``['joint2.x']``)
# instead of the union member pydantic tried.


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _key_path(key: object) -> str:
    """Path segment of a mapping key: ``.name`` for identifiers, ``['a.b']`` otherwise."""
    text = str(key)
    return f".{text}" if text.isidentifier() else f"[{text!r}]"


def _error(kind: str, message: str, subpath: str = "") -> PydanticCustomError:
    # The message is pre-formatted; braces are escaped for pydantic's template formatting.
    return PydanticCustomError(
        kind, message.replace("{", "{{").replace("}", "}}"), {"subpath": subpath}
    )


def _to_float(value: Any, subpath: str = "", *, positive: bool = False) -> float:
    """A finite real number from a YAML scalar (numeric strings such as ``1e-3`` accepted)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str | np.number):
        raise _error("number_type", f"expected a number, got {_show(value)}", subpath)
    try:
        number = float(value)
    except ValueError:
        raise _error("number_type", f"expected a number, got {_show(value)}", subpath) from None
    if not math.isfinite(number):
        raise _error("number_finite", f"expected a finite number, got {_show(value)}", subpath)
    if positive and not number > 0.0:
        raise _error("number_positive", f"must be > 0, got {number:g}", subpath)
    return number


def _nonnegative(value: Any) -> float:
    number = _to_float(value)
    if number < 0.0:
        raise _error("number_nonnegative", f"must be >= 0, got {number:g}")
    return number


def _to_vector(value: Any, *, positive: bool, scalar: bool) -> float | tuple[float, ...]:
    if isinstance(value, list | tuple):
        if not value:
            raise _error("vector_empty", "expected a non-empty list of numbers, got []")
        return tuple(
            _to_float(item, f"[{index}]", positive=positive) for index, item in enumerate(value)
        )
    if scalar:
        try:
            return _to_float(value, positive=positive)
        except PydanticCustomError as error:
            if error.type != "number_type":
                raise
    expected = "a number (used for every joint) or a list of numbers" if scalar else "a list"
    raise _error("vector_type", f"expected {expected}, got {_show(value)}")


def _to_vector_or_mapping(value: Any) -> tuple[float, ...] | dict[str, float]:
    if isinstance(value, dict):
        if not value:
            raise _error("mapping_empty", "expected a non-empty mapping {parameter: value}")
        return {str(key): _to_float(item, _key_path(key)) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return tuple(_to_float(item, f"[{i}]") for i, item in enumerate(value))
    raise _error(
        "vector_type",
        "expected a list of numbers (in the regressor's parameter order) or a mapping "
        f"{{parameter name: value}}, got {_show(value)}",
    )


def _serialize(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_serialize(item) for item in value]
    if isinstance(value, dict):
        return {key: _serialize(item) for key, item in value.items()}
    return value


_SERIALIZER = PlainSerializer(_serialize, return_type=Any)
_NUMBER_SCHEMA = {"type": "number"}
_VECTOR_SCHEMA = {"type": "array", "items": _NUMBER_SCHEMA, "minItems": 1}

#: A finite real number.
Real = Annotated[float, PlainValidator(lambda v: _to_float(v)), WithJsonSchema(_NUMBER_SCHEMA)]
#: A finite number > 0.
PositiveReal = Annotated[
    float,
    PlainValidator(lambda v: _to_float(v, positive=True)),
    WithJsonSchema({"type": "number", "exclusiveMinimum": 0}),
]
#: A list of finite numbers (its length is checked against the model when resolving).
Vector = Annotated[
    tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=False, scalar=False)),
    _SERIALIZER,
    WithJsonSchema(_VECTOR_SCHEMA),
]
#: A positive number used for every joint, or one positive number per joint.
PositiveVector = Annotated[
    float | tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=True, scalar=True)),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA]}),
]
#: A list of kinematic parameter values in the regressor's order, or {name: value}.
ParameterVector = Annotated[
    tuple[float, ...] | dict[str, float],
    PlainValidator(_to_vector_or_mapping),
    _SERIALIZER,
    WithJsonSchema(
        {"anyOf": [_VECTOR_SCHEMA, {"type": "object", "additionalProperties": _NUMBER_SCHEMA}]}
    ),
]


def _to_damping(value: Any) -> float | tuple[float, ...] | tuple[tuple[float, ...], ...]:
    if (
        isinstance(value, list | tuple)
        and value
        and all(isinstance(r, list | tuple) for r in value)
    ):
        rows = []
        for i, row in enumerate(value):
            rows.append(tuple(_to_float(x, f"[{i}][{j}]") for j, x in enumerate(row)))
        return tuple(rows)
    return _to_vector(value, positive=True, scalar=True)


#: Viscous damping B: a number (every joint), a diagonal, or a full symmetric matrix.
Damping = Annotated[
    float | tuple[float, ...] | tuple[tuple[float, ...], ...],
    PlainValidator(_to_damping),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA, {"type": "array"}]}),
]


class _Config(BaseModel):
    """Base of every config section: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _resolve_path(value: Any, info: ValidationInfo) -> Any:
    """Make a path absolute against the config file's folder (``context['base_dir']``)."""
    if value is None or not isinstance(value, str | os.PathLike):
        return value
    path = Path(value).expanduser()
    if not path.is_absolute():
        base = (info.context or {}).get("base_dir") or Path.cwd()
        path = Path(base) / path
    return path.resolve()


# ---------------------------------------------------------------------------- sections
class RobotConfig(_Config):
    """The true arm: a URDF file or an ``example-robot-data`` robot, and its task map.

    Attributes:
        urdf: URDF file; a relative path is relative to the config file's folder.
        example_robot_data: name of an ``example-robot-data`` robot (instead of ``urdf``).
        tip: the task point's frame (a URDF link or joint).
        task_axes: world axes of the task coordinates X, e.g. ``"xy"``.
        gravity: gravity in the base frame.  # [m/s²]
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

    _absolute_urdf = field_validator("urdf", mode="before")(_resolve_path)

    @field_validator("package_dirs", mode="before")
    @classmethod
    def _absolute_package_dirs(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, list | tuple):
            return tuple(_resolve_path(item, info) for item in value)
        return value

    @field_validator("gravity")
    @classmethod
    def _three_components(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if len(value) != 3:
            raise _error("shape", f"expected 3 values (x, y, z) [m/s²], got {len(value)}")
        return value

    @model_validator(mode="after")
    def _one_source(self) -> RobotConfig:
        if (self.urdf is None) == (self.example_robot_data is None):
            raise _error(
                "robot_source",
                "give exactly one of 'urdf' (a file) or 'example_robot_data' (a robot name)",
            )
        return self


class ActuatorsConfig(_Config):
    """The true motors (paper eq. 5), unknown to the controller.

    Attributes:
        L: armature inductances.  # [H]
        R: armature resistances.  # [Ω]
        K_E: back-EMF constants.  # [V·s/rad]
        K_N: torque constants.  # [N·m/A]
        voltage_limit: symmetric voltage bound, or ``None`` for none.  # [V]
    """

    L: PositiveVector  # [H]
    R: PositiveVector  # [Ω]
    K_E: PositiveVector  # [V·s/rad]
    K_N: PositiveVector  # [N·m/A]
    voltage_limit: PositiveVector | None = None  # [V]


class EstimatesConfig(_Config):
    r"""The controller's initial estimates.

    Attributes:
        theta_J: :math:`\hat\theta_J(0)`, kinematic parameters (eq. 12), a list in the
            regressor's order or ``{name: value}``.  # [m]
        L_hat: :math:`\hat L(0)` (eq. 37).  # [H]
        R_hat: :math:`\hat R(0)` (eq. 38).  # [Ω]
        K_E_hat: :math:`\hat K_E(0)` (eq. 39).  # [V·s/rad]
        K_N_hat: :math:`\hat\theta_K(0)`, diagonal of :math:`\hat K_N` in
            :math:`I_d` (eqs. 9, 13).  # [N·m/A]
        K_N_prime_hat: :math:`\hat K'_N(0)` in the voltage law (eqs. 36, 40); ``None``
            means the same as ``K_N_hat`` (as in the paper).  # [N·m/A]
    """

    theta_J: ParameterVector  # [m]
    L_hat: PositiveVector  # [H]
    R_hat: PositiveVector  # [Ω]
    K_E_hat: PositiveVector  # [V·s/rad]
    K_N_hat: PositiveVector  # [N·m/A]
    K_N_prime_hat: PositiveVector | None = None  # [N·m/A]


class BoundsConfig(_Config):
    r"""Projection bounds (eqs. 14-15).

    Attributes:
        theta_J_min: lower bounds of :math:`\hat\theta_J`, list or mapping.  # [m]
        theta_J_max: upper bounds of :math:`\hat\theta_J`, list or mapping.  # [m]
        theta_K_min: lower bound of every :math:`\hat\theta_K` entry.  # [N·m/A]
    """

    theta_J_min: ParameterVector  # [m]
    theta_J_max: ParameterVector  # [m]
    theta_K_min: PositiveReal = 1e-3  # [N·m/A]


class GainsConfig(_Config):
    r"""SP-ID gains; each vector gain is a number (every joint) or one value per joint.

    Attributes:
        k_p: :math:`K_p = k_p I` (eq. 9).
        K_v: :math:`K_v` (eq. 9).
        K_I: :math:`K_I` (eq. 9).
        Lambda: :math:`\Lambda` (eq. 10).
        alpha: :math:`\alpha` (eqs. 10-11).
        K_D: current feedback :math:`K_D` (eq. 36).
        L_1: :math:`L_1`, one value per kinematic parameter (eq. 12).
        L_2: :math:`L_2` (eq. 13).
        L_L: :math:`L_L` (eq. 37).
        L_R: :math:`L_R` (eq. 38).
        L_E: :math:`L_E` (eq. 39).
        L_N: :math:`L_N` (eq. 40).
    """

    k_p: PositiveReal
    K_v: PositiveVector
    K_I: PositiveVector
    Lambda: PositiveVector
    alpha: PositiveReal
    K_D: PositiveVector
    L_1: PositiveVector
    L_2: PositiveVector
    L_L: PositiveVector
    L_R: PositiveVector
    L_E: PositiveVector
    L_N: PositiveVector


class SaturationConfig(_Config):
    """The saturated function s(e) of eqs. 9-13 (see :mod:`rled_control.saturation`).

    Attributes:
        name: registry name, e.g. ``"tanh"`` or ``"linear_saturation"``.
        params: the function's parameters (``gamma``, ...).
    """

    name: str = "tanh"
    params: dict[str, Real] = Field(default_factory=dict)


class IKBranch(_Config):
    """Chooses an inverse-kinematics solution by the sign of one joint.

    Attributes:
        joint: URDF name of a moving joint.
        sign: ``positive`` (q > 0) or ``negative`` (q < 0); angles are wrapped to (−π, π]
            first for joints without finite limits.
    """

    joint: str
    sign: Literal["positive", "negative"]


class InitialStateConfig(_Config):
    """The initial joint position: given, or from inverse kinematics of a task position.

    The joint velocities, currents and controller states start at zero.

    Attributes:
        q0: joint positions.  # [rad] or [m]
        X0: task position; q0 is then solved on the true model.  # [m]
        ik_branch: one or several joint-sign constraints choosing the IK solution.
        ik_seed: joint positions to start the IK from (the solution nearest it wins).
    """

    q0: Vector | None = None
    X0: Vector | None = None
    ik_branch: tuple[IKBranch, ...] | None = None
    ik_seed: Vector | None = None

    @field_validator("ik_branch", mode="before")
    @classmethod
    def _branch_list(cls, value: Any) -> Any:
        return [value] if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _one_of(self) -> InitialStateConfig:
        if (self.q0 is None) == (self.X0 is None):
            raise _error(
                "initial_state", "give exactly one of 'q0' (joints) or 'X0' (task position)"
            )
        if self.q0 is not None and (self.ik_branch is not None or self.ik_seed is not None):
            raise _error(
                "initial_state", "'ik_branch' and 'ik_seed' only apply with 'X0', not 'q0'"
            )
        return self


class NoiseConfig(_Config):
    """Gaussian measurement noise of the sampled-data controller, and its seed.

    Attributes:
        position_std: standard deviation on each task coordinate of X.  # [m]
        velocity_std: standard deviation on each joint velocity.  # [rad/s]
        seed: seed of the noise generator.
    """

    position_std: Annotated[float, PlainValidator(lambda v: _nonnegative(v))] = 0.0  # [m]
    velocity_std: Annotated[float, PlainValidator(lambda v: _nonnegative(v))] = 0.0  # [rad/s]
    seed: int = 0


class SimulationConfig(_Config):
    """How to integrate the closed loop (see :func:`rled_control.simulation.run_closed_loop`).

    Attributes:
        mode: ``continuous`` (controller inside the ODE) or ``sampled`` (zero-order hold).
        method: :func:`scipy.integrate.solve_ivp` method.
        rtol: relative tolerance.
        atol: absolute tolerance.
        sample_rate: controller rate in ``sampled`` mode.  # [Hz]
        output_rate: rate of the stored trajectory.  # [Hz]
        noise: measurement noise, or ``None``.
    """

    mode: Literal["continuous", "sampled"] = "continuous"
    method: Literal["RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"] = "LSODA"
    rtol: PositiveReal = 1e-8
    atol: PositiveReal = 1e-10
    sample_rate: PositiveReal = 1000.0  # [Hz]
    output_rate: PositiveReal = 1000.0  # [Hz]
    noise: NoiseConfig | None = None

    @model_validator(mode="after")
    def _noise_needs_sampling(self) -> SimulationConfig:
        if self.noise is not None and self.mode != "sampled":
            raise _error(
                "noise_mode",
                "measurement noise needs mode: sampled (the continuous-time loop is noise-free)",
            )
        return self


class Scenario(_Config):
    """One closed-loop simulation: true system, controller, initial state and target.

    Attributes:
        name: a short name (used for output folders and titles).
        description: free text.
        robot: the true arm.
        actuators: the true motors.
        damping: the true viscous damping B.  # [N·m·s/rad]
        estimates: the controller's initial estimates.
        bounds: projection bounds.
        gains: controller gains.
        saturation: the saturated function.
        initial_state: q(0) or X(0).
        target: the task-space set point X_d.  # [m]
        horizon: simulated duration.  # [s]
        simulation: integration settings.
    """

    name: str | None = None
    description: str | None = None
    robot: RobotConfig
    actuators: ActuatorsConfig
    damping: Damping  # [N·m·s/rad]
    estimates: EstimatesConfig
    bounds: BoundsConfig
    gains: GainsConfig
    saturation: SaturationConfig = Field(default_factory=SaturationConfig)
    initial_state: InitialStateConfig
    target: Vector  # [m]
    horizon: PositiveReal  # [s]
    simulation: SimulationConfig = Field(default_factory=SimulationConfig)

    # ------------------------------------------------------------------ from an arm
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
        name: str | None = None,
        example_robot_data: str | None = None,
    ) -> Scenario:
        """A complete scenario for ``arm`` without a config file, by the default rules.

        The same as :func:`rled_control.builder.scenario_from_arm`, which documents the
        arguments (``horizon=None``: its default); ``scenario.to_yaml()`` writes the result
        out so the run can be repeated exactly.
        """
        from rled_control.builder import DEFAULT_HORIZON, scenario_from_arm

        return scenario_from_arm(
            arm,
            target,
            q0=q0,
            kinematic_error=kinematic_error,
            actuator_error=actuator_error,
            seed=seed,
            actuators=actuators,
            damping=damping,
            horizon=DEFAULT_HORIZON if horizon is None else horizon,
            mode=mode,
            name=name,
            example_robot_data=example_robot_data,
        )

    # ------------------------------------------------------------------ YAML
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
        data = _parse_yaml(text, source)
        return cls.from_dict(data, base_dir=base_dir, source=source)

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
        if not isinstance(data, dict):
            raise ConfigError(
                "(top level)", f"expected a mapping of sections, got {_show(data)}", source
            )
        context = {"base_dir": Path(base_dir).resolve() if base_dir is not None else Path.cwd()}
        try:
            return cls.model_validate(data, context=context)
        except ValidationError as error:
            raise _config_error(error, source) from None

    def to_yaml(self, *, base_dir: str | os.PathLike[str] | None = None) -> str:
        """The scenario as YAML text that :meth:`from_yaml_text` reads back to an equal one.

        Args:
            base_dir: if given, file paths are written relative to this folder (pass the
                folder the text will be saved in); otherwise they are absolute.
        """
        data = self.model_dump(mode="json")
        if base_dir is not None:
            base = Path(base_dir).resolve()
            robot = data["robot"]
            if robot.get("urdf") is not None:
                robot["urdf"] = os.path.relpath(robot["urdf"], base)
            robot["package_dirs"] = [os.path.relpath(p, base) for p in robot["package_dirs"]]
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)

    # ------------------------------------------------------------------ model-level checks
    def resolve(self, *, source: str | None = None) -> ResolvedScenario:
        """Load the true arm and the regressor; check and convert every value against them.

        Args:
            source: name of the config file, for error messages.

        Raises:
            ConfigError: a wrong vector length, an unknown parameter or joint name, bounds
                that do not contain the initial estimate, an unreachable X0 or target, ...
        """
        return _resolve(self, source)


# ---------------------------------------------------------------------------- loading
class _StrictLoader(yaml.SafeLoader):
    """A YAML loader that rejects duplicate keys (PyYAML keeps the last one silently)."""


class _DuplicateKeyError(yaml.YAMLError):
    def __init__(self, line: int, message: str) -> None:
        super().__init__(message)
        self.line = line
        self.message = message


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        if key in seen:
            raise _DuplicateKeyError(
                line, f"duplicate key {key!r} (first given on line {seen[key]})"
            )
        seen[key] = line
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _parse_yaml(text: str, source: str | None) -> Any:
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except _DuplicateKeyError as error:
        raise ConfigError(f"line {error.line}", error.message, source) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "(yaml)"
        problem = getattr(error, "problem", None) or str(error)
        raise ConfigError(where, f"malformed YAML: {problem}", source) from None


def load_scenario(path: str | os.PathLike[str], *, check: bool = True) -> Scenario:
    """Read a scenario YAML file and validate it.

    Args:
        path: the YAML file. Relative paths inside it are relative to its folder.
        check: also run the model-level checks of :meth:`Scenario.resolve` (vector
            lengths, names, bounds, reachability); they load the URDF and the regressor.

    Raises:
        ConfigError: the file is missing or the scenario is invalid (``error.path``).
    """
    file = Path(path).expanduser()
    source = str(path)
    if file.is_dir():
        raise ConfigError("(file)", f"'{file}' is a folder, not a scenario file", source)
    if not file.is_file():
        raise ConfigError("(file)", f"scenario file not found: '{file}'", source)
    try:
        text = file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(
            "(file)",
            f"not UTF-8 text (byte offset {error.start}); a scenario is a YAML file",
            source,
        ) from None
    scenario = Scenario.from_yaml_text(text, base_dir=file.resolve().parent, source=source)
    if check:
        scenario.resolve(source=source)
    return scenario


def _model_at(loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The config section class reached by following ``loc`` from :class:`Scenario`."""
    current: type[BaseModel] | None = Scenario
    for part in loc:
        if isinstance(part, int) or current is None:
            continue
        field = current.model_fields.get(part)
        if field is None:
            return None
        current = _section_type(field.annotation)
    return current


def _section_type(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for argument in get_args(annotation):
        found = _section_type(argument)
        if found is not None:
            return found
    return None


def _loc_path(loc: Sequence[str | int]) -> str:
    path = ""
    for part in loc:
        if isinstance(part, int):
            path += f"[{part}]"
        elif not path:
            path = str(part)
        else:
            path += _key_path(part)
    return path or "(top level)"


_TYPE_NAMES = {
    "string_type": "a string",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "float_parsing": "a number",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "list_type": "a list",
    "tuple_type": "a list",
    "path_type": "a file path",
}


def _error_message(error: Mapping[str, Any]) -> str:
    kind = error["type"]
    loc = tuple(error["loc"])
    if kind == "extra_forbidden":
        section = _model_at(loc[:-1])
        valid = f"; valid keys: {sorted(section.model_fields)}" if section is not None else ""
        return f"unknown key {str(loc[-1])!r}{valid}"
    if kind == "missing":
        return "required key is missing"
    if kind in _TYPE_NAMES:
        return f"expected {_TYPE_NAMES[kind]}, got {_show(error.get('input'))}"
    if kind == "literal_error":
        return f"{error['msg']}, got {_show(error.get('input'))}"
    message = str(error["msg"])
    return message.removeprefix("Value error, ")


def _config_error(error: ValidationError, source: str | None) -> ConfigError:
    problems = []
    for item in error.errors(include_url=False):
        subpath = (item.get("ctx") or {}).get("subpath", "")
        problems.append((_loc_path(item["loc"]) + subpath, _error_message(item)))
    path, message = problems[0]
    if len(problems) > 1:
        others = "; ".join(f"{p}: {m}" for p, m in problems[1:])
        message += f" (and {len(problems) - 1} more: {others})"
    return ConfigError(path, message, source)


# ---------------------------------------------------------------------------- resolution
@dataclass(frozen=True, eq=False)
class ResolvedScenario:
    """A scenario with its model built and every value as an array of the right shape.

    Attributes:
        scenario: the validated scenario.
        arm: the true arm model.
        regressor: the kinematic regressor (built from the arm's chain structure only).
        actuators: the true motors.
        damping: the true damping B, (n,) or (n, n).  # [N·m·s/rad]
        gains: controller gains.
        estimates: initial estimates.
        bounds: projection bounds.
        saturation: the saturated function.
        q0: initial joint positions (n,).  # [rad] or [m]
        target: X_d (m,).  # [m]
    """

    scenario: Scenario
    arm: ArmModel
    regressor: KinematicRegressor
    actuators: Actuators
    damping: Array
    gains: SPIDGains
    estimates: SPIDEstimates
    bounds: SPIDBounds
    saturation: SaturationFunction
    q0: Array
    target: Array

    @property
    def theta_J_true(self) -> Array:
        """The true kinematic parameters (the regressor's nominal values, from the URDF)."""
        return np.asarray(self.regressor.theta_nominal, dtype=float)

    def plant(self) -> RLEDPlant:
        """The true RLED plant (arm, motors, damping)."""
        from rled_control.plant import RLEDPlant

        return RLEDPlant(self.arm, self.actuators, self.damping)

    def controller(self) -> SPIDController:
        """A fresh SP-ID controller at its initial estimates; it sees only the regressor."""
        from rled_control.controllers.spid import SPIDController

        return SPIDController(
            self.regressor,
            self.target,
            self.gains,
            self.estimates,
            self.bounds,
            saturation=self.saturation,
        )


class _Checker:
    """Model-level checks: shapes, names, bounds; raises ConfigError naming the path."""

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> ConfigError:
        return ConfigError(path, message, self.source)

    def vector(self, path: str, value: float | tuple[float, ...], size: int, what: str) -> Array:
        if isinstance(value, tuple):
            if len(value) != size:
                plural = "value" if size == 1 else "values"
                raise self.fail(path, f"expected {size} {plural} ({what}), got {len(value)}")
            return np.array(value, dtype=float)
        return np.full(size, float(value))

    def parameters(
        self, path: str, value: tuple[float, ...] | dict[str, float], regressor: Any
    ) -> Array:
        names = tuple(regressor.names)
        if isinstance(value, tuple):
            return self.vector(
                path, value, len(names), f"one per kinematic parameter {list(names)}"
            )
        dropped = tuple(getattr(regressor, "dropped", ()))
        for key in value:
            if key not in names:
                hint = (
                    " (it cannot be identified from the task velocity and is left out)"
                    if key in dropped
                    else ""
                )
                raise self.fail(
                    path + _key_path(key),
                    f"unknown kinematic parameter {key!r}{hint}; parameters of this chain: "
                    f"{list(names)}",
                )
        missing = [name for name in names if name not in value]
        if missing:
            raise self.fail(
                path, f"missing kinematic parameters {missing} (all of {list(names)} are needed)"
            )
        return np.array([value[name] for name in names], dtype=float)


def _element(value: tuple[float, ...] | dict[str, float], index: int, name: str) -> str:
    return _key_path(name) if isinstance(value, dict) else f"[{index}]"


def _load_arm(robot: RobotConfig, check: _Checker) -> ArmModel:
    from rled_control.model import MissingInertiaError

    arm = _load_arm_model(robot, check)
    try:
        arm.check_inertias()
    except MissingInertiaError as error:
        raise check.fail("robot", str(error)) from None
    return arm


def _load_arm_model(robot: RobotConfig, check: _Checker) -> ArmModel:
    from rled_control.errors import (
        InvalidTaskAxesError,
        UnknownFrameError,
        UnknownJointError,
        UrdfParseError,
    )
    from rled_control.model import ArmModel

    gravity = tuple(robot.gravity)
    try:
        if robot.urdf is not None:
            if not robot.urdf.is_file():
                raise check.fail(
                    "robot.urdf",
                    f"URDF file not found: '{robot.urdf}' (relative paths are relative to the "
                    "config file's folder)",
                )
            return ArmModel.from_urdf(
                robot.urdf,
                tip=robot.tip,
                task_axes=robot.task_axes,
                gravity=gravity,
                package_dirs=list(robot.package_dirs) or None,
                locked_joints=dict(robot.locked_joints),
            )
        try:
            return ArmModel.from_example_robot_data(
                str(robot.example_robot_data),
                tip=robot.tip,
                task_axes=robot.task_axes,
                gravity=gravity,
                locked_joints=dict(robot.locked_joints),
            )
        except KeyError as error:
            if isinstance(error, UnknownFrameError | UnknownJointError):
                raise
            raise check.fail("robot.example_robot_data", str(error)) from None
    except UnknownFrameError as error:
        raise check.fail("robot.tip", str(error)) from None
    except UnknownJointError as error:
        raise check.fail("robot.locked_joints", str(error)) from None
    except InvalidTaskAxesError as error:
        raise check.fail("robot.task_axes", str(error)) from None
    except UrdfParseError as error:
        raise check.fail("robot.urdf", str(error)) from None
    except ConfigError:
        raise
    except RLEDControlError as error:
        raise check.fail("robot", str(error)) from None


def _resolve(scenario: Scenario, source: str | None) -> ResolvedScenario:
    from rled_control.actuators import Actuators
    from rled_control.controllers.spid import SPIDBounds, SPIDEstimates, SPIDGains
    from rled_control.kinematics import KinematicRegressor
    from rled_control.saturation import get_saturation

    check = _Checker(source)
    arm = _load_arm(scenario.robot, check)
    try:
        regressor = KinematicRegressor(arm)
    except RLEDControlError as error:
        raise check.fail("robot", f"no kinematic regressor for this chain: {error}") from None
    n, m = arm.n, arm.m
    names = tuple(regressor.names)
    l = len(names)  # noqa: E741 (the paper's symbol)
    per_joint = f"one per joint {list(arm.joint_names)}" if n > 1 else "one per joint"

    def joint_vector(path: str, value: float | tuple[float, ...]) -> Array:
        return check.vector(path, value, n, "one per joint" if n <= 1 else per_joint)

    # True system.
    true = scenario.actuators
    values = {k: joint_vector(f"actuators.{k}", getattr(true, k)) for k in ("L", "R", "K_E", "K_N")}
    limit = (
        joint_vector("actuators.voltage_limit", true.voltage_limit)
        if true.voltage_limit is not None
        else None
    )
    actuators = Actuators(
        inductance=values["L"],
        resistance=values["R"],
        back_emf=values["K_E"],
        torque_constant=values["K_N"],
        voltage_limit=limit,
    )
    damping = _damping(scenario.damping, n, check)

    # Estimates and bounds.
    est = scenario.estimates
    theta_J = check.parameters("estimates.theta_J", est.theta_J, regressor)
    K_N_hat = joint_vector("estimates.K_N_hat", est.K_N_hat)
    K_N_prime = (
        joint_vector("estimates.K_N_prime_hat", est.K_N_prime_hat)
        if est.K_N_prime_hat is not None
        else K_N_hat.copy()
    )
    bounds_cfg = scenario.bounds
    lower = check.parameters("bounds.theta_J_min", bounds_cfg.theta_J_min, regressor)
    upper = check.parameters("bounds.theta_J_max", bounds_cfg.theta_J_max, regressor)
    for i, name in enumerate(names):
        if not lower[i] < upper[i]:
            raise check.fail(
                "bounds.theta_J_min" + _element(bounds_cfg.theta_J_min, i, name),
                f"lower bound {lower[i]:g} is not below the upper bound {upper[i]:g} of "
                f"parameter {name!r}",
            )
        if not lower[i] <= theta_J[i] <= upper[i]:
            side, bound = ("min", lower[i]) if theta_J[i] < lower[i] else ("max", upper[i])
            field = bounds_cfg.theta_J_min if side == "min" else bounds_cfg.theta_J_max
            relation = "below" if side == "min" else "above"
            raise check.fail(
                f"bounds.theta_J_{side}" + _element(field, i, name),
                f"the bounds do not contain the initial estimate of {name!r}: "
                f"estimates.theta_J{_element(est.theta_J, i, name)} = {theta_J[i]:g} is "
                f"{relation} theta_J_{side} = {bound:g}",
            )
    for i in range(n):
        if not K_N_hat[i] >= bounds_cfg.theta_K_min:
            raise check.fail(
                f"estimates.K_N_hat[{i}]"
                if isinstance(est.K_N_hat, tuple)
                else "estimates.K_N_hat",
                f"initial estimate {K_N_hat[i]:g} is below bounds.theta_K_min = "
                f"{bounds_cfg.theta_K_min:g}",
            )
    estimates = SPIDEstimates(
        theta_J=theta_J,
        theta_K=K_N_hat,
        L=joint_vector("estimates.L_hat", est.L_hat),
        R=joint_vector("estimates.R_hat", est.R_hat),
        K_E=joint_vector("estimates.K_E_hat", est.K_E_hat),
        K_N_prime=K_N_prime,
    )
    bounds = SPIDBounds(theta_J_min=lower, theta_J_max=upper, theta_K_min=bounds_cfg.theta_K_min)

    # Gains.
    g = scenario.gains
    gains = SPIDGains(
        k_p=g.k_p,
        K_v=joint_vector("gains.K_v", g.K_v),
        K_I=joint_vector("gains.K_I", g.K_I),
        Lambda=joint_vector("gains.Lambda", g.Lambda),
        alpha=g.alpha,
        K_D=joint_vector("gains.K_D", g.K_D),
        L_1=check.vector("gains.L_1", g.L_1, l, f"one per kinematic parameter {list(names)}"),
        L_2=joint_vector("gains.L_2", g.L_2),
        L_L=joint_vector("gains.L_L", g.L_L),
        L_R=joint_vector("gains.L_R", g.L_R),
        L_E=joint_vector("gains.L_E", g.L_E),
        L_N=joint_vector("gains.L_N", g.L_N),
    )

    try:
        saturation = get_saturation(scenario.saturation.name, **scenario.saturation.params)
    except KeyError as error:
        raise check.fail("saturation.name", str(error).strip("\"'")) from None
    except (TypeError, ValueError) as error:
        raise check.fail("saturation.params", str(error)) from None

    # Target and initial state, on the true model.
    axes = f"task axes '{arm.task_axes}'"
    target = check.vector("target", scenario.target, m, f"one per task axis, {axes}")
    reach = inverse_kinematics(arm, target)
    if not reach.converged:
        raise check.fail(
            "target",
            f"X_d = {target.tolist()} m is out of reach of the arm (tip '{arm.tip}', {axes}): "
            f"no joint position within the joint limits puts the tip there; the closest found "
            f"is {reach.residual:.4g} m away",
        )
    q0 = _initial_joints(scenario.initial_state, arm, check)
    return ResolvedScenario(
        scenario=scenario,
        arm=arm,
        regressor=regressor,
        actuators=actuators,
        damping=damping,
        gains=gains,
        estimates=estimates,
        bounds=bounds,
        saturation=saturation,
        q0=q0,
        target=target,
    )


def _damping(value: Any, n: int, check: _Checker) -> Array:
    if isinstance(value, tuple) and value and isinstance(value[0], tuple):
        matrix = np.array(value, dtype=float) if all(len(r) == n for r in value) else None
        if matrix is None or matrix.shape != (n, n):
            raise check.fail(
                "damping",
                f"expected a {n}x{n} matrix (one row per joint), got row lengths "
                f"{[len(r) for r in value]}",
            )
        if (
            not np.allclose(matrix, matrix.T)
            or np.linalg.eigvalsh(0.5 * (matrix + matrix.T))[0] <= 0
        ):
            raise check.fail("damping", "the matrix must be symmetric positive definite")
        return matrix
    return check.vector("damping", value, n, "one per joint")


def _initial_joints(state: InitialStateConfig, arm: ArmModel, check: _Checker) -> Array:
    names = list(arm.joint_names)
    if state.q0 is not None:
        q0 = check.vector("initial_state.q0", state.q0, arm.n, f"one per joint {names}")
        for k, name in enumerate(names):
            if not arm.lower_limits[k] <= q0[k] <= arm.upper_limits[k]:
                raise check.fail(
                    f"initial_state.q0[{k}]",
                    f"{q0[k]:g} is outside the limits [{arm.lower_limits[k]:g}, "
                    f"{arm.upper_limits[k]:g}] of joint {name!r}",
                )
        return q0
    X0 = check.vector(
        "initial_state.X0", state.X0 or (), arm.m, f"one per task axis '{arm.task_axes}'"
    )
    seed = (
        check.vector("initial_state.ik_seed", state.ik_seed, arm.n, f"one per joint {names}")
        if state.ik_seed is not None
        else None
    )
    branches = []
    for k, branch in enumerate(state.ik_branch or ()):
        if branch.joint not in names:
            path = "initial_state.ik_branch" + (f"[{k}]" if len(state.ik_branch or ()) > 1 else "")
            raise check.fail(
                path + ".joint", f"unknown joint {branch.joint!r}; moving joints: {names}"
            )
        branches.append((names.index(branch.joint), 1 if branch.sign == "positive" else -1))
    solution = inverse_kinematics(arm, X0, seed=seed, branches=branches)
    if not solution.converged:
        wanted = ", ".join(f"{b.joint} {b.sign}" for b in state.ik_branch or ())
        where = f" with {wanted}" if wanted else ""
        raise check.fail(
            "initial_state.X0",
            f"X0 = {X0.tolist()} m is not reachable{where} within the joint limits (tip "
            f"'{arm.tip}', task axes '{arm.task_axes}'); the closest found is "
            f"{solution.residual:.4g} m away",
        )
    return solution.q


# ---------------------------------------------------------------------------- simulation
def scenario_metadata(resolved: ResolvedScenario) -> dict[str, Any]:
    """The JSON-able description of a resolved scenario stored in a result's metadata."""
    arm, scenario = resolved.arm, resolved.scenario
    return {
        "scenario_name": scenario.name,
        "urdf_path": str(Path(arm.urdf_path).resolve()),
        "example_robot_data": scenario.robot.example_robot_data,
        "tip": arm.tip,
        "task_axes": arm.task_axes,
        "package_dirs": [str(p) for p in arm.package_dirs],
        "locked_joints": {k: float(v) for k, v in arm.locked_joints.items()},
        "gravity": [float(x) for x in arm.gravity],
        "scenario_yaml": scenario.to_yaml(),
        "theta_J_min": resolved.bounds.theta_J_min.tolist(),
        "theta_J_max": resolved.bounds.theta_J_max.tolist(),
        "theta_K_min": float(resolved.bounds.theta_K_min),
        "theta_J_true": resolved.theta_J_true.tolist(),
        "q0": resolved.q0.tolist(),
        "joint_lower_limits": [float(v) if np.isfinite(v) else None for v in arm.lower_limits],
        "joint_upper_limits": [float(v) if np.isfinite(v) else None for v in arm.upper_limits],
        "X0": resolved.arm.position(resolved.q0).tolist(),
        "saturation": {"name": scenario.saturation.name, **scenario.saturation.params},
    }


def simulate(
    scenario: Scenario | ResolvedScenario, *, progress: bool | None = None
) -> SimulationResult:
    """Simulate a scenario: build the plant and the SP-ID controller, run the closed loop.

    Args:
        scenario: a scenario (resolved here) or an already resolved one.
        progress: show a progress bar (``None``: the simulator's default).

    Returns:
        The trajectory, with ``metadata`` describing the scenario (see
        :func:`scenario_metadata`).

    Raises:
        ConfigError: the scenario fails a model-level check.
        SimulationDivergedError: the closed loop diverged (its ``result`` is the partial
            trajectory).
    """
    from rled_control.simulation import MeasurementNoise, run_closed_loop

    resolved = scenario.resolve() if isinstance(scenario, Scenario) else scenario
    config = resolved.scenario.simulation
    noise = None
    if config.noise is not None:
        noise = MeasurementNoise(**config.noise.model_dump())
    return run_closed_loop(
        resolved.plant(),
        resolved.controller(),
        resolved.q0,
        resolved.scenario.horizon,
        mode=config.mode,
        method=config.method,
        rtol=config.rtol,
        atol=config.atol,
        sample_rate=config.sample_rate,
        output_rate=config.output_rate,
        noise=noise,
        progress=progress,
        metadata=scenario_metadata(resolved),
    )
