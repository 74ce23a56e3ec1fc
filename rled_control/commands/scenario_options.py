"""Command-line options that say which scenario to run, shared by ``run``, ``compare``, ``check``.

Two ways:

* ``CONFIG``, a scenario YAML file; ``--mode``, ``--q0``, ``--target`` and ``--gravity`` then
  change its scenario (:func:`apply_config_overrides`), and the options that only mean
  something without a config (``--tip``, ``--task-axes``, ``--lock``, ``--package-dir``,
  ``--kinematic-error``, ``--actuator-error``, ``--seed``, ``--no-composite``, and the path's
  ``--no-path``, ``--allow-start-collision``, ``--planning-budget``) are refused
  rather than ignored;
* any arm without a config file (``--robot NAME | --urdf PATH --tip FRAME --target X [Y
  [Z]]``, with ``--q0``, ``--kinematic-error``, ``--actuator-error``, ``--seed``, ``--mode``,
  ``--no-composite``, ``--no-path``, ``--allow-start-collision``, ``--planning-budget S``),
  loaded through :mod:`rled_control.commands.arm_options`; the scenario is built by the
  default rules of :mod:`rled_control.design.from_arm` (with the path planned before the
  run unless ``--no-path``: a refusal of the planner is an error, exit 2, before anything
  is simulated).

``--set PATH=VALUE`` (repeatable) then sets any scenario field by its path, as on ``rled-control
sweep`` (:func:`rled_control.scenario.paths.with_values`: validated, errors naming the path),
and ``--plugin PATH_OR_MODULE`` (repeatable) names plug-ins, imported by
:func:`rled_control.cli.main` before anything else (:mod:`rled_control.config.plugins`).

With ``controller=True`` the command also takes ``--controller NAME``: another registered
controller on the same scenario, its section by its rule from the SP-ID one
(:func:`rled_control.scenario.scenario_for`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rled_control.commands.argument_types import (
    add_plugin_argument,
    assignment,
    finite_number,
    positive_number,
    relative_error,
    seed,
)
from rled_control.commands.arm_options import add_arm_arguments, arm_from_arguments
from rled_control.errors import InvalidParameterError, RLEDControlError

if TYPE_CHECKING:
    from rled_control.scenario import Scenario

__all__ = [
    "UsageError",
    "add_scenario_arguments",
    "apply_config_overrides",
    "config_source",
    "controller_names",
    "scenario_from_arguments",
]


class UsageError(RLEDControlError, ValueError):
    """The command line names no scenario, or mixes a config file with arm options."""


def controller_names() -> list[str]:
    """The registered controller types (the choices of ``--controller``)."""
    from rled_control.scenario import controller_types

    return [entry.name for entry in controller_types()]


def add_scenario_arguments(parser: argparse.ArgumentParser, *, controller: bool = False) -> None:
    """Declare ``CONFIG``, the any-arm options, ``--set``, ``--plugin`` (and ``--controller``)."""
    parser.add_argument(
        "config", type=Path, nargs="?", default=None, help="scenario YAML file (see configs/)"
    )
    parser.add_argument(
        "--set",
        type=assignment,
        action="append",
        default=[],
        metavar="PATH=VALUE",
        dest="overrides",
        help="set a scenario field by its path (YAML value), e.g. controller.gains.k_p=150; "
        "repeatable (with --controller: set on the scenario it is derived from)",
    )
    add_plugin_argument(parser)
    arm = parser.add_argument_group(
        "any arm without a config file (instead of CONFIG); with CONFIG, --mode, --q0, "
        "--target and --gravity change its scenario and the others are refused"
    )
    add_arm_arguments(arm, required=False, tip_required=False)
    arm.add_argument(
        "--target",
        type=finite_number,
        nargs="+",
        default=None,
        metavar="X",
        help="X_d, one value per task axis [m]",
    )
    arm.add_argument(
        "--q0", type=finite_number, nargs="+", default=None, help="start joint positions [rad or m]"
    )
    arm.add_argument(
        "--kinematic-error",
        type=relative_error,
        default=None,
        help="relative error of the initial link-length estimates (e.g. 0.2; default 0)",
    )
    arm.add_argument(
        "--actuator-error",
        type=relative_error,
        default=None,
        help="relative error of the initial L, R, K_E, K_N estimates (e.g. 0.3; default 0)",
    )
    arm.add_argument(
        "--seed", type=seed, default=None, help="seed of the drawn estimates (default 0)"
    )
    arm.add_argument(
        "--mode",
        choices=("continuous", "sampled"),
        default=None,
        help="simulation mode (default continuous)",
    )
    arm.add_argument(
        "--engine",
        choices=("pinocchio", "mujoco"),
        default=None,
        help="the engine of the true plant (plant.engine; default the scenario's, pinocchio); "
        "mujoco runs in sampled mode, which it selects unless --mode says otherwise",
    )
    arm.add_argument(
        "--no-composite",
        action="store_true",
        help="the paper's kinematic law (12) without the composite term (Gamma = 0)",
    )
    arm.add_argument(
        "--no-path",
        action="store_true",
        help="no planned path: the paper's constant set-point, the start searched by believed "
        "flow (the builder before the path; default: a path planned on the believed model, "
        "controller.reference_path)",
    )
    arm.add_argument(
        "--allow-start-collision",
        action="store_true",
        help="plan the path from a --q0 in self-collision (its link pairs left unchecked) "
        "instead of refusing it",
    )
    arm.add_argument(
        "--velocity-shaping",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the metric-shaped velocity reference (controller.velocity_shaping, DESIGN.md "
        "section 13, an extension; default off)",
    )
    arm.add_argument(
        "--planning-budget",
        type=positive_number,
        default=None,
        metavar="S",
        help="wall-time budget of the path's RRT-Connect search [s] (default 1)",
    )
    if controller:
        parser.add_argument(
            "--controller",
            choices=controller_names(),
            default=None,
            help="run this controller on the scenario instead of its own (its gains by its "
            "rule from the scenario's SP-ID ones; default: the scenario's controller)",
        )


#: arm options that CONFIG states for itself, with the reason they cannot apply to it
_REFUSED_WITH_CONFIG = {
    "--tip": "task",
    "--task-axes": "task",
    "--lock": "task",
    "--package-dir": "task",
    "--kinematic-error": "estimates",
    "--actuator-error": "estimates",
    "--seed": "estimates",
    "--no-composite": "gains",
    "--no-path": "path",
    "--allow-start-collision": "path",
    "--planning-budget": "path",
    "--[no-]velocity-shaping": "shaping",
}
_REFUSAL_REASONS = {
    "task": "the config's estimates, bounds and target are stated for its own arm, tip and "
    "task axes (robot.tip, robot.task_axes, robot.locked_joints, robot.package_dirs): edit "
    "them together in the file",
    "estimates": "these options draw the initial estimates of an arm run without a config, and the "
    "config states its own (the estimates section; the measurement-noise seed is "
    "simulation.noise.seed)",
    "path": "the path is planned when a scenario is built from an arm; a config states its "
    "own (controller.reference_path, absent: no path)",
    "shaping": "the config states its own (controller.velocity_shaping, absent: off)",
    "gains": "the config states its own gains (controller.gains.Gamma = 0 is the paper's "
    "law (12) without the composite term)",
}


def _option_value(args: argparse.Namespace, flag: str) -> Any:
    """The option's value, ``None`` when not given (an empty ``--lock`` list, an unset switch)."""
    if flag == "--[no-]velocity-shaping":  # either spelling given is a value (default None)
        return getattr(args, "velocity_shaping", None)
    value = getattr(args, flag.removeprefix("--").replace("-", "_"), None)
    return None if value is False or (isinstance(value, list) and not value) else value


def apply_config_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The config's scenario with ``--mode``, ``--q0``, ``--target``, ``--gravity`` applied.

    ``--mode`` sets ``simulation.mode``, ``--q0`` replaces ``initial_state`` by those joint
    positions, ``--target`` sets ``target`` and ``--gravity`` sets ``robot.gravity``; the
    result is validated again (e.g. measurement noise needs ``--mode sampled``).

    Raises:
        UsageError: an option that cannot apply to a config (``--tip``, ``--task-axes``,
            ``--lock``, ``--package-dir``, ``--kinematic-error``, ``--actuator-error``,
            ``--seed``, ``--no-composite``, the path's and the shaping's switches) was given.
        ConfigError: the changed scenario is invalid.
    """
    from rled_control.scenario import Scenario

    refused = [flag for flag in _REFUSED_WITH_CONFIG if _option_value(args, flag) is not None]
    if refused:
        reasons = dict.fromkeys(_REFUSED_WITH_CONFIG[flag] for flag in refused)
        raise UsageError(
            "; ".join(
                " and ".join(f for f in refused if _REFUSED_WITH_CONFIG[f] == reason)
                + f" cannot apply to CONFIG: {_REFUSAL_REASONS[reason]}"
                for reason in reasons
            )
        )
    changes: list[str] = []
    data = scenario.model_dump(mode="json")
    engine = getattr(args, "engine", None)
    if engine is not None:
        from rled_control.scenario.engine import with_engine

        data = with_engine(data, engine)
        changes.append(f"--engine {engine}")
    if args.mode is not None:
        data["simulation"]["mode"] = args.mode
        changes.append(f"--mode {args.mode}")
    if args.q0 is not None:
        data["initial_state"] = {"q0": list(args.q0)}
        changes.append("--q0")
    if args.target is not None:
        data["target"] = list(args.target)
        changes.append("--target")
    if args.gravity is not None:
        data["robot"]["gravity"] = list(args.gravity)
        changes.append("--gravity")
    if not changes:
        return scenario
    return Scenario.from_dict(data, source=config_source(args))


def config_source(args: argparse.Namespace) -> str:
    """The config file's name for error messages, with the options that changed it."""
    flags = [
        flag
        for flag in ("--engine", "--mode", "--q0", "--target", "--gravity")
        if _option_value(args, flag) is not None
    ]
    return f"{args.config} with {', '.join(flags)}" if flags else str(args.config)


def scenario_from_arguments(args: argparse.Namespace) -> tuple[Scenario, str]:
    """The scenario the command line asks for, and the default name of its output folder.

    Raises:
        UsageError: neither CONFIG nor ``--urdf``/``--robot``, both, arm options missing,
            or an arm option that cannot apply to CONFIG.
        InvalidParameterError: ``--q0`` does not give one value per joint.
        ConfigError: ``--controller`` on a scenario whose controller is not SP-ID, or a
            ``--set`` value that does not suit its field (the error names the path).
        ScenarioPathError: a ``--set`` path that is malformed or cannot be followed.
    """
    from rled_control.scenario import scenario_for

    scenario, name = _chosen_scenario(args)
    overrides = dict(getattr(args, "overrides", None) or [])
    if overrides:
        from rled_control.scenario.paths import with_values

        scenario = with_values(scenario, overrides, source=_set_source(args))
    chosen = getattr(args, "controller", None)
    if chosen is not None and chosen != scenario.controller.type:
        scenario = scenario_for(scenario, chosen)
        name = f"{name}_{chosen}"
    return scenario, name


def _set_source(args: argparse.Namespace) -> str:
    """What the ``--set`` values changed, for their errors."""
    what = str(args.config) if args.config is not None else "the arm's scenario"
    return f"{what} with --set"


def _chosen_scenario(args: argparse.Namespace) -> tuple[Scenario, str]:
    """CONFIG with its overrides, or the arm's scenario by the default rules."""
    from rled_control.scenario import load_scenario

    arm_options = args.urdf is not None or args.robot is not None
    if args.config is not None and arm_options:
        raise UsageError("give either CONFIG or --urdf/--robot with --tip and --target, not both")
    if args.config is not None:
        # without overrides, the file's own checks (errors name its keys as it spells them);
        # with them, the changed scenario is checked when it is resolved
        overridden = config_source(args) != str(args.config)
        scenario = load_scenario(args.config, check=not overridden)
        return apply_config_overrides(scenario, args), Path(args.config).stem
    if not arm_options:
        raise UsageError(
            "say what to run: a scenario file (rled-control run configs/paper_case1.yaml) or "
            "an arm (rled-control run --robot ur5 --tip tool0 --target 0.4 0.2 0.5)"
        )
    missing = [
        flag for flag, value in (("--tip", args.tip), ("--target", args.target)) if value is None
    ]
    if missing:
        raise UsageError(f"with --urdf/--robot, also give {' and '.join(missing)}")
    from rled_control.design.from_arm import scenario_from_arm

    arm = arm_from_arguments(args)
    if args.q0 is not None and len(args.q0) != arm.n:
        raise InvalidParameterError(
            "--q0",
            list(args.q0),
            f"give {arm.n} values, one per joint {list(arm.joint_names)} [rad or m]",
        )
    scenario = scenario_from_arm(
        arm,
        args.target,
        q0=args.q0,
        kinematic_error=args.kinematic_error or 0.0,
        actuator_error=args.actuator_error or 0.0,
        seed=args.seed or 0,
        mode=args.mode or "continuous",
        composite=not getattr(args, "no_composite", False),
        example_robot_data=args.robot,
        path=not getattr(args, "no_path", False),
        allow_start_collision=getattr(args, "allow_start_collision", False),
        planning_budget=getattr(args, "planning_budget", None),
        velocity_shaping=bool(getattr(args, "velocity_shaping", None)),
    )
    engine = getattr(args, "engine", None)
    if engine is not None:
        from rled_control.scenario import Scenario
        from rled_control.scenario.engine import with_engine

        data = with_engine(scenario.model_dump(mode="json"), engine)
        if args.mode is not None:
            data["simulation"]["mode"] = args.mode
        scenario = Scenario.from_dict(data)
    return scenario, str(scenario.name)
