r"""The scenario schema: the sections of a scenario YAML file as immutable pydantic models.

A :class:`Scenario` names the *true* system (the arm's URDF, its motors and damping, paper
eqs. 4-5), the controller with its own sections (``controller: {type: spid, gains: ...,
estimates: ..., bounds: ..., saturation: ...}``; each type's section is registered in
:mod:`rled_control.config.registry`), the initial state, the task-space target
:math:`X_d`, and how to integrate. Validation here is structural (keys, types, signs); what
depends on the arm is checked by :mod:`rled_control.scenario.resolution`.

The entry points :meth:`Scenario.from_yaml_text`, :meth:`Scenario.from_dict`,
:meth:`Scenario.resolve` and :meth:`Scenario.from_arm` are the public face of the later stages
(:mod:`~rled_control.scenario.loading`, :mod:`~rled_control.scenario.resolution`,
:mod:`rled_control.design.from_arm`); each imports its stage when called, so this module imports
none of them and the package's modules import one way.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, get_args

import yaml
from pydantic import (
    BaseModel,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationInfo,
    field_validator,
    model_validator,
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
    NonNegativeReal,
    PositiveReal,
    PositiveVector,
    Real,
    Vector,
    absolute_path,
    absolute_paths,
    config_value_error,
    key_path,
    show,
)
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import MIN_HORIZON, MeasurementNoise, SimulationSettings
from rled_control.plant.camera import Camera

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


class IKBranch(ConfigSection):
    """Chooses an inverse-kinematics solution by the sign of one joint.

    Attributes:
        joint: URDF name of a moving joint.
        sign: ``positive`` (q > 0) or ``negative`` (q < 0); angles are wrapped to (−π, π]
            first for joints without finite limits.
    """

    joint: str
    sign: Literal["positive", "negative"]


class InitialStateConfig(ConfigSection):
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
            raise config_value_error(
                "initial_state", "give exactly one of 'q0' (joints) or 'X0' (task position)"
            )
        if self.q0 is not None and (self.ik_branch is not None or self.ik_seed is not None):
            raise config_value_error(
                "initial_state", "'ik_branch' and 'ik_seed' only apply with 'X0', not 'q0'"
            )
        return self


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

    @field_validator("horizon")
    @classmethod
    def _long_enough(cls, value: float) -> float:
        if value < MIN_HORIZON:
            raise config_value_error(
                "horizon", f"must be at least {MIN_HORIZON:g} s (MIN_HORIZON), got {value:g}"
            )
        return value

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
        composite: bool = True,
        name: str | None = None,
        example_robot_data: str | None = None,
        controller: str = "spid",
    ) -> Scenario:
        """A complete scenario for ``arm`` without a config file, by the default rules.

        The same as :func:`rled_control.design.from_arm.scenario_from_arm`, which documents the
        arguments (``horizon=None``: the builder's rule,
        :func:`rled_control.design.from_arm.default_horizon`; ``controller``: a registered type, its
        section by its rule from the SP-ID one the defaults give); ``scenario.to_yaml()``
        writes the result out so the run can be repeated exactly.
        """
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
        if base_dir is not None:
            base = Path(base_dir).resolve()
            robot = data["robot"]
            if robot.get("urdf") is not None:
                robot["urdf"] = os.path.relpath(robot["urdf"], base)
            robot["package_dirs"] = [os.path.relpath(p, base) for p in robot["package_dirs"]]
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)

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
