"""Which scenario ``rled-control run`` runs: CONFIG (with its overrides) or an arm's defaults.

``rled-control run CONFIG`` loads the file; ``--mode``, ``--q0``, ``--target`` and
``--gravity`` then change its scenario (:func:`apply_config_overrides`), and the options that
only mean something without a config (``--tip``, ``--task-axes``, ``--lock``,
``--package-dir``, ``--kinematic-error``, ``--actuator-error``, ``--seed``) are refused
rather than ignored. ``rled-control run --robot NAME | --urdf PATH --tip FRAME --target
X...`` loads the arm through :mod:`rled_control.commands.arm_options` and builds the scenario
by the default rules of :mod:`rled_control.builder`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rled_control.commands.arm_options import arm_from_arguments
from rled_control.errors import InvalidParameterError, RLEDControlError

if TYPE_CHECKING:
    from rled_control.scenario import Scenario


class UsageError(RLEDControlError, ValueError):
    """The command line names no scenario, or mixes a config file with arm options."""


#: arm options that CONFIG states for itself, with the reason they cannot apply to it
_REFUSED_WITH_CONFIG = {
    "--tip": "task",
    "--task-axes": "task",
    "--lock": "task",
    "--package-dir": "task",
    "--kinematic-error": "estimates",
    "--actuator-error": "estimates",
    "--seed": "estimates",
}
_REFUSAL_REASONS = {
    "task": "the config's estimates, bounds and target are stated for its own arm, tip and "
    "task axes (robot.tip, robot.task_axes, robot.locked_joints, robot.package_dirs): edit "
    "them together in the file",
    "estimates": "these options draw the initial estimates of an arm run without a config, and the "
    "config states its own (the estimates section; the measurement-noise seed is "
    "simulation.noise.seed)",
}


def _option_value(args: argparse.Namespace, flag: str) -> Any:
    """The option's value, ``None`` when it was not given (an empty ``--lock`` list too)."""
    value = getattr(args, flag.removeprefix("--").replace("-", "_"), None)
    return value if value != [] else None


def apply_config_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The config's scenario with ``--mode``, ``--q0``, ``--target``, ``--gravity`` applied.

    ``--mode`` sets ``simulation.mode``, ``--q0`` replaces ``initial_state`` by those joint
    positions, ``--target`` sets ``target`` and ``--gravity`` sets ``robot.gravity``; the
    result is validated again (e.g. measurement noise needs ``--mode sampled``).

    Raises:
        UsageError: an option that cannot apply to a config (``--tip``, ``--task-axes``,
            ``--lock``, ``--package-dir``, ``--kinematic-error``, ``--actuator-error``,
            ``--seed``) was given.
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
        for flag in ("--mode", "--q0", "--target", "--gravity")
        if _option_value(args, flag) is not None
    ]
    return f"{args.config} with {', '.join(flags)}" if flags else str(args.config)


def scenario_from_arguments(args: argparse.Namespace) -> tuple[Scenario, str]:
    """The scenario the command line asks for, and the default name of its output folder.

    Raises:
        UsageError: neither CONFIG nor ``--urdf``/``--robot``, both, arm options missing,
            or an arm option that cannot apply to CONFIG.
        InvalidParameterError: ``--q0`` does not give one value per joint.
    """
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
    from rled_control.builder import scenario_from_arm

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
    )
    return scenario, str(scenario.name)
