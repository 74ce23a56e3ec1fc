r"""The scenario of one run: a base, the run's named inputs and its path values.

This is what a worker does before simulating, and what the planner does once per base to
validate a spec. A run is described by plain, picklable values, so that any Dask worker can
rebuild its scenario without the client's files (only the URDF, or the
``example-robot-data`` robot, must be there):

* a :data:`BaseRecipe`: a :class:`ScenarioRecipe` (a scenario's data, from a config file or
  given inline) or an :class:`ArmRecipe` (an arm and the rules of
  :func:`rled_control.design.from_arm.scenario_from_arm`);
* :class:`RunInputs`, the named inputs ``seed``, ``kinematic_error``, ``actuator_error``,
  ``target``, ``mode``;
* the path values ``(path, value)`` of the spec's ``overrides``, ``grid`` and ``random``.

**Arm base.** The named inputs are the builder's arguments, so a run is exactly
``rled-control run --robot R --tip T [--lock J=V ...] --target ... --kinematic-error E
--actuator-error A --seed S --mode M`` (the horizon too: the builder's prediction); the path
values then change the built scenario (the default rules are not re-applied: a changed gain
is that gain, the rest as derived).

**Scenario base.** The path values are applied first, then the named inputs:
``target`` sets ``target``, ``mode`` sets ``simulation.mode``, and the error levels redraw
the initial estimates around the scenario's *true* values by the rule of the arm path
(:func:`rled_control.design.uncertainty.draw_estimates`, seeded by ``seed``, 0 without a seed
axis):

* ``kinematic_error`` σ_J redraws :math:`\hat\theta_J(0)` around the URDF's
  :math:`\theta_J` and sets the bounds ``controller.bounds.theta_J_min``/``theta_J_max``
  around both;
* ``actuator_error`` σ_A redraws :math:`\hat L, \hat R, \hat K_E` and
  :math:`\hat K_N = \hat K'_N` around the scenario's true ``actuators``.

These are the SP-ID controller's sections (``controller.estimates``, ``controller.bounds``);
on a base whose controller's type does not declare them (``spid_estimates``, see
:func:`redrawn_controllers`) the error axes are refused. An estimate group whose error is
not an axis keeps the scenario's values: a sweep of ``kinematic_error`` over
``paper_case2.yaml`` keeps that case's wrong motor estimates. The scenario's gains and
``theta_K_min`` are kept. **Controllers axis**: a run's ``controller`` input then derives
that controller's section from the run's SP-ID scenario (estimates already redrawn) by the
controller's rule, as ``rled-control compare`` does (:func:`scenario_for_run`), so the error
axes reach every controller with a ``from_spid`` rule, plug-ins included. With measurement
noise (``simulation.noise``), ``seed`` also seeds the noise. :data:`NAMED_FIELDS` lists the
fields each named input sets; a spec path on one of them is refused.

**The plant engine.** ``plant.engine`` is a path like any other (``grid: {plant.engine:
[pinocchio, mujoco]}``, ``--engine`` on the command line). A run on ``mujoco`` whose mode is
continuous is switched to the sampled mode (MuJoCo's only one), as ``run --engine mujoco``
does, unless the run sets the mode itself (a ``mode`` axis, or a path on ``simulation.mode``).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rled_control.errors import RLEDControlError
from rled_control.sweep.paths import ScenarioPath, set_path

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.plant.actuators import Actuators
    from rled_control.scenario import Scenario

#: The scenario fields each named input sets (on a scenario base; on an arm base, the
#: builder derives them). A spec path that overlaps one of them is refused.
NAMED_FIELDS: Mapping[str, tuple[str, ...]] = {
    "kinematic_error": (
        "controller.estimates.theta_J",
        "controller.bounds.theta_J_min",
        "controller.bounds.theta_J_max",
    ),
    "actuator_error": (
        "controller.estimates.L_hat",
        "controller.estimates.R_hat",
        "controller.estimates.K_E_hat",
        "controller.estimates.K_N_hat",
        "controller.estimates.K_N_prime_hat",
    ),
    "targets": ("target",),
    "mode": ("simulation.mode",),
    "seeds": ("simulation.noise.seed",),
    "controllers": ("controller.type",),
}


def redrawn_controllers() -> tuple[str, ...]:
    """The controller types whose initial estimates the error axes redraw on a scenario base.

    Those whose registered type declares ``spid_estimates`` (the sections
    :func:`_redraw_estimates` writes are theirs), in registration order.
    """
    from rled_control.config.registry import controller_types

    return tuple(entry.name for entry in controller_types() if entry.spid_estimates)


def __getattr__(name: str) -> Any:
    """``REDRAWN_CONTROLLERS``, the first name of :func:`redrawn_controllers` (read now)."""
    if name == "REDRAWN_CONTROLLERS":
        return redrawn_controllers()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class RedrawError(RLEDControlError, ValueError):
    """An error axis asks to redraw the estimates of a controller that has none of SP-ID's.

    Attributes:
        controller: the base's controller type.
    """

    def __init__(self, controller: str) -> None:
        self.controller = controller
        super().__init__(
            f"kinematic_error and actuator_error redraw the initial estimates of a "
            f"{' or '.join(redrawn_controllers())} controller; this scenario's controller is "
            f"{controller!r}"
        )


@dataclass(frozen=True)
class RunInputs:
    """The named inputs of one run; ``None`` where the spec has no such axis.

    Attributes:
        seed: seed of the drawn estimates (and of the measurement noise).
        kinematic_error: relative error of the initial θ̂_J.
        actuator_error: relative error of the initial L̂, R̂, K̂_E, K̂_N.
        target: X_d, one value per task axis.  # [m]
        mode: ``continuous`` or ``sampled``.
        controller: the controller type the run derives from its SP-ID scenario (the
            ``controllers`` axis), or ``None``: the scenario's own.
    """

    seed: int | None = None
    kinematic_error: float | None = None
    actuator_error: float | None = None
    target: tuple[float, ...] | None = None
    mode: str | None = None
    controller: str | None = None


@dataclass(frozen=True)
class ScenarioRecipe:
    """A base given as a complete scenario.

    Attributes:
        data: the scenario's data as canonical JSON text (``Scenario.model_dump(mode="json")``).
    """

    data: str

    @classmethod
    def of(cls, scenario: Scenario) -> ScenarioRecipe:
        """The recipe of a validated scenario."""
        return cls(json.dumps(scenario.model_dump(mode="json"), sort_keys=True))


@dataclass(frozen=True)
class ArmRecipe:
    """A base given as an arm, completed by the rules of the builder.

    Attributes:
        robot: ``example-robot-data`` name, or ``None``.
        urdf: URDF file, or ``None``.
        tip: the tip frame.
        task_axes: the task axes.
        gravity: gravity in the base frame.  # [m/s²]
        q0: start joint positions, or ``None`` for the builder's rule.  # [rad] or [m]
        target: X_d when no ``targets`` axis gives it.  # [m]
        locked_joints: ``(joint, value)`` of the joints locked off the chain.  # [rad] or [m]
        package_dirs: folders of ``package://`` meshes (with ``urdf``).
        composite: the composite kinematic term on (Γ by its rule) or off (Γ = 0).
        path: the reference path planned on the believed model (the builder's default) or
            not (``rled-control run --no-path``); part of the run's id, so a sweep resumed
            across the change does not mix runs with and without it.
    """

    robot: str | None
    urdf: str | None
    tip: str
    task_axes: str
    gravity: tuple[float, float, float]
    q0: tuple[float, ...] | None
    target: tuple[float, ...] | None
    locked_joints: tuple[tuple[str, float], ...] = ()
    package_dirs: tuple[str, ...] = ()
    composite: bool = True
    path: bool = True


BaseRecipe = ScenarioRecipe | ArmRecipe


def overlaps_named(path: ScenarioPath, named: Sequence[str]) -> str | None:
    """The named input (of ``named``) whose fields ``path`` touches, or ``None``."""
    for name in named:
        for field in NAMED_FIELDS.get(name, ()):
            if path.overlaps(ScenarioPath.parse(field)):
                return name
    return None


@functools.lru_cache(maxsize=16)
def _arm(
    robot: str | None,
    urdf: str | None,
    tip: str,
    task_axes: str,
    gravity: tuple[float, ...],
    locked_joints: tuple[tuple[str, float], ...],
    package_dirs: tuple[str, ...],
) -> ArmModel:
    """The arm of an arm recipe, loaded once per process (as ``rled-control run`` loads it)."""
    from rled_control.arm.model import ArmModel

    options: dict[str, Any] = {
        "tip": tip,
        "task_axes": task_axes,
        "gravity": gravity,
        "locked_joints": dict(locked_joints) or None,
    }
    if robot is not None:
        return ArmModel.from_example_robot_data(robot, **options)
    return ArmModel.from_urdf(str(urdf), package_dirs=list(package_dirs) or None, **options)


def arm_of(recipe: ArmRecipe) -> ArmModel:
    """The (cached) arm model of an arm recipe."""
    return _arm(
        recipe.robot,
        recipe.urdf,
        recipe.tip,
        recipe.task_axes,
        tuple(recipe.gravity),
        tuple(recipe.locked_joints),
        tuple(recipe.package_dirs),
    )


@dataclass(frozen=True)
class _Truth:
    names: tuple[str, ...]
    theta_J: Any
    actuators: Actuators


@functools.lru_cache(maxsize=64)
def _truth(key: str) -> _Truth:
    """The true θ_J (from the URDF) and motors of a scenario, given as its data's JSON.

    Called with the base's data after the path values only (before the target, the mode and
    the estimates change), so the runs of one grid point share one resolution per process.
    """
    from rled_control.scenario import Scenario

    resolved = Scenario.from_dict(json.loads(key)).resolve()
    return _Truth(tuple(resolved.regressor.names), resolved.theta_J_true, resolved.actuators)


def _redraw_estimates(data: dict[str, Any], inputs: RunInputs, truth: _Truth) -> dict[str, Any]:
    """The data with the SP-ID estimates (and θ_J bounds) redrawn; see the module's rules.

    Raises:
        RedrawError: the scenario's controller is not one of :func:`redrawn_controllers`.
    """
    from rled_control.config.registry import DEFAULT_CONTROLLER
    from rled_control.design.uncertainty import draw_estimates

    controller = dict(data["controller"])
    kind = str(controller.get("type", DEFAULT_CONTROLLER))
    if kind not in redrawn_controllers():
        raise RedrawError(kind)
    drawn = draw_estimates(
        truth.theta_J,
        truth.actuators,
        inputs.kinematic_error or 0.0,
        inputs.actuator_error or 0.0,
        inputs.seed or 0,
    )
    estimates, bounds = dict(controller["estimates"]), dict(controller["bounds"])

    def per_parameter(values: Any) -> dict[str, float]:
        return {name: float(v) for name, v in zip(truth.names, values, strict=True)}

    if inputs.kinematic_error is not None:
        estimates["theta_J"] = per_parameter(drawn.theta_J)
        bounds["theta_J_min"] = per_parameter(drawn.theta_J_min)
        bounds["theta_J_max"] = per_parameter(drawn.theta_J_max)
    if inputs.actuator_error is not None:
        estimates["L_hat"] = drawn.inductance.tolist()
        estimates["R_hat"] = drawn.resistance.tolist()
        estimates["K_E_hat"] = drawn.back_emf.tolist()
        estimates["K_N_hat"] = drawn.torque_constant.tolist()
        estimates["K_N_prime_hat"] = drawn.torque_constant.tolist()
    return {**data, "controller": {**controller, "estimates": estimates, "bounds": bounds}}


def _apply(data: dict[str, Any], overrides: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    for path, value in overrides:
        data = set_path(data, ScenarioPath.parse(path), value)
    return data


def _seed_noise(data: dict[str, Any], seed: int | None) -> dict[str, Any]:
    simulation = data.get("simulation")
    if seed is not None and isinstance(simulation, dict) and simulation.get("noise") is not None:
        data = set_path(data, ScenarioPath.parse("simulation.noise.seed"), int(seed))
    return data


def scenario_data(
    recipe: BaseRecipe, inputs: RunInputs, overrides: Sequence[tuple[str, Any]]
) -> dict[str, Any]:
    """The data of a run's scenario (not yet validated); see the module's rules.

    Raises:
        ScenarioPathError: a path cannot be followed through the scenario's data.
        RLEDControlError: the arm cannot be loaded or built (arm recipes), or the scenario's
            true values cannot be resolved (a redraw of its estimates).
    """
    if isinstance(recipe, ArmRecipe):
        from rled_control.design.from_arm import scenario_from_arm

        target = inputs.target if inputs.target is not None else recipe.target
        built = scenario_from_arm(
            arm_of(recipe),
            list(target or ()),
            q0=recipe.q0,
            kinematic_error=inputs.kinematic_error or 0.0,
            actuator_error=inputs.actuator_error or 0.0,
            seed=inputs.seed or 0,
            mode=inputs.mode or "continuous",
            composite=recipe.composite,
            example_robot_data=recipe.robot,
            path=recipe.path,
        )  # the call of `rled-control run --robot/--urdf` (commands.run.scenario_from_arguments)
        data = _apply(built.model_dump(mode="json"), overrides)
        return _seed_noise(_engine_mode(data, inputs, overrides), inputs.seed)
    data = _apply(json.loads(recipe.data), overrides)
    redraw = inputs.kinematic_error is not None or inputs.actuator_error is not None
    truth = _truth(json.dumps(data, sort_keys=True)) if redraw else None
    if inputs.target is not None:
        data["target"] = list(inputs.target)
    if inputs.mode is not None:
        data = set_path(data, ScenarioPath.parse("simulation.mode"), inputs.mode)
    if truth is not None:
        data = _redraw_estimates(data, inputs, truth)
    return _seed_noise(_engine_mode(data, inputs, overrides), inputs.seed)


def _engine_mode(
    data: dict[str, Any], inputs: RunInputs, overrides: Sequence[tuple[str, Any]]
) -> dict[str, Any]:
    """A MuJoCo run in the sampled mode, unless the run itself sets the mode.

    ``plant.engine: mujoco`` runs in sampled mode only; as ``run --engine mujoco`` does, a
    scenario in the continuous mode is switched to it (:func:`rled_control.scenario.engine.
    with_engine`). A ``mode`` axis or a path on ``simulation.mode`` is kept as given, and a
    continuous MuJoCo run is then refused by its path.
    """
    plant = data.get("plant")
    if not (isinstance(plant, dict) and plant.get("engine") == "mujoco"):
        return data
    given = inputs.mode is not None or any(
        ScenarioPath.parse(path).overlaps(ScenarioPath.parse("simulation.mode"))
        for path, _ in overrides
    )
    if given:
        return data
    from rled_control.scenario.engine import with_engine

    return with_engine(data, "mujoco")


def scenario_for_run(
    recipe: BaseRecipe, inputs: RunInputs, overrides: Sequence[tuple[str, Any]]
) -> Scenario:
    """The validated scenario of a run.

    With a ``controller`` input, the scenario (SP-ID's, its estimates redrawn) is turned into
    that controller's by its rule (:func:`rled_control.scenario.scenario_for`).

    Raises:
        ConfigError: the changed scenario is invalid (``error.path`` names the field), or
            the controller has no rule from SP-ID.
        ScenarioPathError, RLEDControlError: as :func:`scenario_data`.
    """
    from rled_control.scenario import Scenario, scenario_for

    scenario = Scenario.from_dict(scenario_data(recipe, inputs, overrides))
    if inputs.controller is not None:
        return scenario_for(scenario, inputs.controller)
    return scenario
