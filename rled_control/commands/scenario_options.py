"""Command-line options that say which scenario to run, shared by ``run``, ``compare``, ``check``.

Two ways: a scenario YAML file (``CONFIG``), or any arm without a config file (``--robot NAME |
--urdf PATH --tip FRAME --target X [Y [Z]]``, with ``--q0``, ``--kinematic-error``,
``--actuator-error``, ``--seed``, ``--mode``); the latter builds the scenario by the default
rules of :mod:`rled_control.builder`. With ``controller=True`` the command also takes
``--controller NAME``: another registered controller on the same scenario, its section by its
rule from the SP-ID one (:func:`rled_control.scenario.scenario_for`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rled_control.commands.arm_options import add_arm_arguments, arm_from_arguments
from rled_control.errors import RLEDControlError

if TYPE_CHECKING:
    from rled_control.scenario import Scenario

__all__ = [
    "UsageError",
    "add_scenario_arguments",
    "controller_names",
    "positive_number",
    "relative_error",
    "scenario_from_arguments",
]


class UsageError(RLEDControlError, ValueError):
    """The command line names no scenario, or mixes a config file with arm options."""


def relative_error(text: str) -> float:
    """A relative error in [0, 1); an :mod:`argparse` type."""
    value = float(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(
            f"a relative error lies in [0, 1) (e.g. 0.2 for ±20 %), got {text}"
        )
    return value


def positive_number(text: str) -> float:
    """A number > 0 (seconds, a speed bound); an :mod:`argparse` type."""
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def controller_names() -> list[str]:
    """The registered controller types (the choices of ``--controller``)."""
    from rled_control.scenario import controller_types

    return [entry.name for entry in controller_types()]


def add_scenario_arguments(parser: argparse.ArgumentParser, *, controller: bool = False) -> None:
    """Declare ``CONFIG`` and the any-arm options (and ``--controller`` with ``controller``)."""
    parser.add_argument(
        "config", type=Path, nargs="?", default=None, help="scenario YAML file (see configs/)"
    )
    arm = parser.add_argument_group("any arm without a config file (instead of CONFIG)")
    add_arm_arguments(arm, required=False, tip_required=False)
    arm.add_argument(
        "--target",
        type=float,
        nargs="+",
        default=None,
        metavar="X",
        help="X_d, one value per task axis [m]",
    )
    arm.add_argument(
        "--q0", type=float, nargs="+", default=None, help="start joint positions [rad or m]"
    )
    arm.add_argument(
        "--kinematic-error",
        type=relative_error,
        default=0.0,
        help="relative error of the initial link-length estimates (e.g. 0.2)",
    )
    arm.add_argument(
        "--actuator-error",
        type=relative_error,
        default=0.0,
        help="relative error of the initial L, R, K_E, K_N estimates (e.g. 0.3)",
    )
    arm.add_argument("--seed", type=int, default=0, help="seed of the drawn estimates")
    arm.add_argument(
        "--mode", choices=("continuous", "sampled"), default="continuous", help="simulation mode"
    )
    if controller:
        parser.add_argument(
            "--controller",
            choices=controller_names(),
            default=None,
            help="run this controller on the scenario instead of its own (its gains by its "
            "rule from the scenario's SP-ID ones; default: the scenario's controller)",
        )


def scenario_from_arguments(args: argparse.Namespace) -> tuple[Scenario, str]:
    """The scenario the command line asks for, and the default name of its output folder.

    Raises:
        UsageError: neither CONFIG nor ``--urdf``/``--robot``, both, or arm options missing.
        ConfigError: ``--controller`` on a scenario whose controller is not SP-ID.
    """
    from rled_control.scenario import load_scenario, scenario_for

    arm_options = args.urdf is not None or args.robot is not None
    if args.config is not None and arm_options:
        raise UsageError("give either CONFIG or --urdf/--robot with --tip and --target, not both")
    chosen = getattr(args, "controller", None)
    if args.config is not None:
        scenario = load_scenario(args.config)
        name = Path(args.config).stem
    elif not arm_options:
        raise UsageError(
            "say what to run: a scenario file (configs/paper_case1.yaml) or an arm "
            "(--robot ur5 --tip tool0 --target 0.4 0.2 0.5)"
        )
    else:
        missing = [
            flag
            for flag, value in (("--tip", args.tip), ("--target", args.target))
            if value is None
        ]
        if missing:
            raise UsageError(f"with --urdf/--robot, also give {' and '.join(missing)}")
        from rled_control.builder import scenario_from_arm

        scenario = scenario_from_arm(
            arm_from_arguments(args),
            args.target,
            q0=args.q0,
            kinematic_error=args.kinematic_error,
            actuator_error=args.actuator_error,
            seed=args.seed,
            mode=args.mode,
            example_robot_data=args.robot,
        )
        name = str(scenario.name)
    if chosen is not None and chosen != scenario.controller.type:
        scenario = scenario_for(scenario, chosen)
        name = f"{name}_{chosen}"
    return scenario, name
