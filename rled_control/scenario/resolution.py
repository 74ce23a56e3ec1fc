"""Resolution: a validated scenario checked against its arm and turned into model objects.

:func:`resolve_scenario` loads the true arm and the kinematic regressor and checks everything
that depends on them: vector lengths (``gains.K_v: expected 2 values (one per joint), got
3``), parameter names, bounds that contain the initial estimates, and that the initial
position and the target are reachable (inverse kinematics on the *true* model). Every failure
is a :class:`~rled_control.errors.ConfigError` naming its config path. The result, a
:class:`ResolvedScenario`, builds the plant and the controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import ConfigError, RLEDControlError
from rled_control.ik import inverse_kinematics
from rled_control.record import ScenarioRecord
from rled_control.scenario.schema import InitialStateConfig, RobotConfig, Scenario
from rled_control.scenario.values import key_path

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
    from rled_control.saturation import SaturationFunction
    from rled_control.settings import SimulationSettings

__all__ = ["ResolvedScenario", "resolve_scenario"]

Array = np.ndarray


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
        simulation: how to integrate.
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
    simulation: SimulationSettings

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


def _element(value: tuple[float, ...] | dict[str, float], index: int, name: str) -> str:
    return key_path(name) if isinstance(value, dict) else f"[{index}]"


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


def resolve_scenario(scenario: Scenario, source: str | None = None) -> ResolvedScenario:
    """Resolve ``scenario`` against its arm (see :meth:`Scenario.resolve`)."""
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
        theta_L=joint_vector("estimates.L_hat", est.L_hat),
        theta_R=joint_vector("estimates.R_hat", est.R_hat),
        theta_KE=joint_vector("estimates.K_E_hat", est.K_E_hat),
        theta_KN_prime=K_N_prime,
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
        simulation=scenario.simulation.settings(),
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
