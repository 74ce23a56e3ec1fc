"""Resolution: a validated scenario checked against its arm and turned into model objects.

:func:`resolve_scenario` loads the true arm and the kinematic regressor and checks everything
that depends on them: vector lengths (``controller.gains.K_v: expected 2 values (one per
joint), got 3``), parameter names, bounds that contain the initial estimates, the damping
matrix, and that the initial position and the target are reachable (inverse kinematics on
the *true* model). Every failure is a :class:`~rled_control.errors.ConfigError` naming its
config path. The domain objects own their rules (:class:`~rled_control.plant.rled_plant.RLEDPlant`
the damping's, the controller its bounds'); this module maps their errors onto paths.

The controller's section is resolved by its registered type
(:mod:`rled_control.config.registry`), with a :class:`ResolutionContext` that names paths
inside the section. The result, a :class:`ResolvedScenario`, builds the plant and the
controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.arm.derived import DerivedCache, content_key
from rled_control.arm.ik import IKSolution, inverse_kinematics
from rled_control.config.registry import ControllerInputs, ControllerType, controller_type
from rled_control.config.values import key_path
from rled_control.errors import ConfigError, InvalidParameterError, RLEDControlError
from rled_control.plant.joint_stops import JointStops
from rled_control.results.record import ScenarioRecord
from rled_control.scenario.schema import (
    ACTUATOR_FIELDS,
    InitialStateConfig,
    RobotConfig,
    Scenario,
)

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.controllers.base import Controller
    from rled_control.integration.settings import SimulationSettings
    from rled_control.kinematics import KinematicRegressor
    from rled_control.plant.actuators import Actuators
    from rled_control.plant.rled_plant import RLEDPlant

__all__ = ["ResolutionContext", "ResolvedScenario", "out_of_reach", "resolve_scenario"]

Array = np.ndarray

#: The inverse kinematics of the reach check and of X0 for each arm content in this process
#: (:mod:`rled_control.arm.derived`): the runs of a sweep share their targets and starts.
REACH: DerivedCache[IKSolution] = DerivedCache(256)


@dataclass(frozen=True, eq=False)
class ResolvedScenario:
    """A scenario with its model built and every value as an array of the right shape.

    Attributes:
        scenario: the validated scenario.
        arm: the true arm model.
        regressor: the kinematic regressor (built from the arm's chain structure only).
        actuators: the true motors.
        damping: the true damping B, (n,) or (n, n).  # [N·m·s/rad]
        stops: the hard stops at the joint limits, or ``None`` (switched off, or no limits).
        controller_type: the registered type the scenario names.
        controller_settings: that type's resolved settings (for ``spid``, a
            :class:`~rled_control.controllers.spid.config.SPIDSettings`: gains, estimates, bounds,
            saturation, adapt).
        q0: initial joint positions (n,).  # [rad] or [m]
        target: X_d (m,).  # [m]
        simulation: how to integrate.
    """

    scenario: Scenario
    arm: ArmModel
    regressor: KinematicRegressor
    actuators: Actuators
    damping: Array
    stops: JointStops | None
    controller_type: ControllerType[Any, Any]
    controller_settings: Any
    q0: Array
    target: Array
    simulation: SimulationSettings
    build_plant: Any = None  # () -> the true plant of plant.engine (None: Pinocchio's)

    @property
    def theta_J_true(self) -> Array:
        """The true kinematic parameters (the regressor's nominal values, from the URDF)."""
        return np.asarray(self.regressor.theta_nominal, dtype=float)

    def record(self) -> ScenarioRecord:
        """What a run's record keeps of the scenario: name, YAML, robot name, true θ_J."""
        return ScenarioRecord(
            name=self.scenario.name,
            yaml=self.scenario.to_yaml(),
            example_robot_data=self.scenario.robot.example_robot_data,
            kinematic_parameters=dict(
                zip(self.regressor.names, self.theta_J_true.tolist(), strict=True)
            ),
        )

    def plant(self) -> RLEDPlant:
        """The true RLED plant (arm, motors, damping, hard stops) of ``plant.engine``."""
        from rled_control.plant.rled_plant import RLEDPlant

        if self.build_plant is not None:
            plant: RLEDPlant = self.build_plant()
            return plant
        return RLEDPlant(self.arm, self.actuators, self.damping, stops=self.stops)

    def controller(self) -> Controller:
        """A fresh controller at its initial state, built by its registered type.

        It sees the regressor and the target; the true plant only if its type declares
        ``reads_true_model``.
        """
        return self.controller_type.build(
            self.controller_settings,
            _inputs(self.controller_type, self.regressor, self.target, self.plant),
        )


def _inputs(
    entry: ControllerType[Any, Any], regressor: KinematicRegressor, target: Array, plant: Any
) -> ControllerInputs:
    return ControllerInputs(
        regressor=regressor, target=target, plant=plant() if entry.reads_true_model else None
    )


class ResolutionContext:
    """Model-level checks that raise :class:`ConfigError` naming the path.

    Paths given to the methods are relative to :attr:`prefix` (``"controller"`` inside the
    controller's section), so a controller's ``resolve`` names its own keys.

    Attributes:
        source: the config file, for messages.
        arm: the true arm.
        regressor: the kinematic regressor.
        target: X_d (m,), once resolved. [m]
        prefix: the path of the section being resolved.
    """

    def __init__(
        self,
        source: str | None,
        arm: ArmModel,
        regressor: KinematicRegressor,
        *,
        target: Array | None = None,
        prefix: str = "",
        inputs: ControllerInputs | None = None,
    ) -> None:
        self.source = source
        self.arm = arm
        self.regressor = regressor
        self.target = target
        self.prefix = prefix
        self._inputs = inputs

    def within(self, prefix: str, inputs: ControllerInputs) -> ResolutionContext:
        """The context for the section at ``prefix``, whose controller gets ``inputs``."""
        return ResolutionContext(
            self.source,
            self.arm,
            self.regressor,
            target=inputs.target,
            prefix=prefix,
            inputs=inputs,
        )

    def inputs(self) -> ControllerInputs:
        """What the section's controller is built from (only inside a controller section)."""
        if self._inputs is None:
            raise RuntimeError("ResolutionContext.inputs() outside a controller section")
        return self._inputs

    def fail(self, path: str, message: str) -> ConfigError:
        """The ConfigError for ``path`` (relative to :attr:`prefix`)."""
        full = ".".join(part for part in (self.prefix, path) if part).replace(".[", "[")
        return ConfigError(full or "(top level)", message, self.source)

    def vector(self, path: str, value: float | tuple[float, ...], size: int, what: str) -> Array:
        """``value`` as ``size`` numbers: a number for every entry, or a list of ``size``."""
        if isinstance(value, tuple):
            if len(value) != size:
                plural = "value" if size == 1 else "values"
                raise self.fail(path, f"expected {size} {plural} ({what}), got {len(value)}")
            return np.array(value, dtype=float)
        return np.full(size, float(value))

    def joint_vector(self, path: str, value: float | tuple[float, ...]) -> Array:
        """``value`` as one number per joint (a number: the same for every joint)."""
        n = self.arm.n
        what = f"one per joint {list(self.arm.joint_names)}" if n > 1 else "one per joint"
        return self.vector(path, value, n, what)

    def parameters(self, path: str, value: tuple[float, ...] | dict[str, float]) -> Array:
        """Kinematic parameter values, a list in the regressor's order or {name: value}."""
        names = tuple(self.regressor.names)
        if isinstance(value, tuple):
            return self.vector(
                path, value, len(names), f"one per kinematic parameter {list(names)}"
            )
        dropped = tuple(getattr(self.regressor, "dropped", ()))
        for key in value:
            if key not in names:
                hint = (
                    " (it cannot be identified from the task velocity and is left out)"
                    if key in dropped
                    else ""
                )
                raise self.fail(
                    path + key_path(key),
                    f"unknown kinematic parameter {key!r}{hint}; parameters of this chain: "
                    f"{list(names)}",
                )
        missing = [name for name in names if name not in value]
        if missing:
            raise self.fail(
                path, f"missing kinematic parameters {missing} (all of {list(names)} are needed)"
            )
        return np.array([value[name] for name in names], dtype=float)

    @staticmethod
    def element(value: tuple[float, ...] | dict[str, float], index: int, name: str) -> str:
        """The path segment of entry ``index`` (named ``name``) of a list or a mapping."""
        return key_path(name) if isinstance(value, dict) else f"[{index}]"


def out_of_reach(arm: ArmModel, target: Array) -> str | None:
    """Why the true arm cannot put its tip at ``target`` X_d (m,), or ``None`` when it can.

    Inverse kinematics within the joint limits (:func:`~rled_control.arm.ik.inverse_kinematics`),
    solved once per arm content and target (a sweep's runs share their targets).
    """
    reach = REACH.get(
        (content_key(arm), tuple(target.tolist())), lambda: inverse_kinematics(arm, target)
    )
    if reach.converged:
        return None
    axes = f"task axes '{arm.task_axes}'"
    return (
        f"X_d = {target.tolist()} m is out of reach of the arm (tip '{arm.tip}', {axes}): "
        f"no joint position within the joint limits puts the tip there; the closest found "
        f"is {reach.residual:.4g} m away"
    )


def resolve_scenario(scenario: Scenario, source: str | None = None) -> ResolvedScenario:
    """Resolve ``scenario`` against its arm (see :meth:`Scenario.resolve`)."""
    from rled_control.kinematics import KinematicRegressor
    from rled_control.plant.actuators import Actuators
    from rled_control.plant.rled_plant import RLEDPlant

    arm = _load_arm(scenario.robot, source)
    try:
        regressor = KinematicRegressor(arm)
    except RLEDControlError as error:
        message = f"no kinematic regressor for this chain: {error}"
        raise ConfigError("robot", message, source) from None
    check = ResolutionContext(source, arm, regressor)

    # True system: the plant owns the damping's rules (shape, symmetric positive definite).
    true = scenario.actuators
    values = {
        field: check.joint_vector(f"actuators.{key}", getattr(true, key))
        for key, field in ACTUATOR_FIELDS.items()
    }
    optional = {
        key: check.joint_vector(f"actuators.{key}", getattr(true, key))
        for key in ("voltage_limit", "rated_current")
        if getattr(true, key) is not None
    }
    actuators = Actuators(**values, **optional)
    given = scenario.damping
    damping_value = np.full(arm.n, given) if isinstance(given, float) else given
    try:
        RLEDPlant(arm, actuators, damping_value)
    except InvalidParameterError as error:
        raise check.fail("damping", error.requirement) from None
    damping = np.array(damping_value, dtype=float)
    limits = scenario.joint_limits
    stops = JointStops.from_arm(arm, frequency=limits.stop_frequency) if limits.stops else None

    # Target and initial state, on the true model.
    axes = f"task axes '{arm.task_axes}'"
    target = check.vector("target", scenario.target, arm.m, f"one per task axis, {axes}")
    unreachable = out_of_reach(arm, target)
    if unreachable is not None:
        raise check.fail("target", unreachable)
    q0 = _initial_joints(scenario.initial_state, arm, check)

    # The controller, by its registered type.
    entry = controller_type(scenario.controller.type)

    from rled_control.scenario.engine import engine_plant

    plant = engine_plant(scenario, arm, actuators, damping, stops, source)
    inputs = _inputs(
        entry,
        regressor,
        target,
        plant if plant is not None else lambda: RLEDPlant(arm, actuators, damping, stops=stops),
    )
    settings = entry.resolve(scenario.controller, check.within("controller", inputs))
    return ResolvedScenario(
        scenario=scenario,
        arm=arm,
        regressor=regressor,
        actuators=actuators,
        damping=damping,
        stops=stops,
        controller_type=entry,
        controller_settings=settings,
        q0=q0,
        target=target,
        simulation=scenario.simulation.settings(),
        build_plant=plant,
    )


def _load_arm(robot: RobotConfig, source: str | None) -> ArmModel:
    from rled_control.arm.model import MissingInertiaError

    arm = _load_arm_model(robot, source)
    try:
        arm.check_inertias()
    except MissingInertiaError as error:
        raise ConfigError("robot", str(error), source) from None
    return arm


def _load_arm_model(robot: RobotConfig, source: str | None) -> ArmModel:
    from rled_control.arm.model import ArmModel
    from rled_control.errors import (
        InvalidTaskAxesError,
        UnknownFrameError,
        UnknownJointError,
        UrdfParseError,
    )

    gravity = tuple(robot.gravity)
    try:
        if robot.urdf is not None:
            if not robot.urdf.is_file():
                raise ConfigError(
                    "robot.urdf",
                    f"URDF file not found: '{robot.urdf}' (relative paths are relative to the "
                    "config file's folder)",
                    source,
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
            raise ConfigError("robot.example_robot_data", str(error), source) from None
    except UnknownFrameError as error:
        raise ConfigError("robot.tip", str(error), source) from None
    except UnknownJointError as error:
        raise ConfigError("robot.locked_joints", str(error), source) from None
    except InvalidTaskAxesError as error:
        raise ConfigError("robot.task_axes", str(error), source) from None
    except UrdfParseError as error:
        raise ConfigError("robot.urdf", str(error), source) from None
    except ConfigError:
        raise
    except RLEDControlError as error:
        raise ConfigError("robot", str(error), source) from None


def _initial_joints(state: InitialStateConfig, arm: ArmModel, check: ResolutionContext) -> Array:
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
    key = (
        content_key(arm),
        tuple(X0.tolist()),
        None if seed is None else tuple(seed.tolist()),
        tuple(branches),
    )
    solution = REACH.get(key, lambda: inverse_kinematics(arm, X0, seed=seed, branches=branches))
    if not solution.converged:
        wanted = ", ".join(f"{b.joint} {b.sign}" for b in state.ik_branch or ())
        where = f" with {wanted}" if wanted else ""
        raise check.fail(
            "initial_state.X0",
            f"X0 = {X0.tolist()} m is not reachable{where} within the joint limits (tip "
            f"'{arm.tip}', task axes '{arm.task_axes}'); the closest found is "
            f"{solution.residual:.4g} m away",
        )
    return np.array(solution.q, dtype=float)
