"""Command-line options that name an arm, shared by ``run``, ``info``, ``frames``, ``regressor``.

One vocabulary: ``--urdf PATH`` or ``--robot NAME`` (an example-robot-data robot), mutually
exclusive; ``info``, ``frames`` and ``regressor`` also take the URDF as a positional argument,
an alias of ``--urdf``. Then ``--tip``, ``--task-axes``, ``--gravity``, ``--package-dir`` and
``--lock JOINT=VALUE`` where the command uses them. :func:`add_arm_arguments` declares them
and :func:`arm_from_arguments` loads the :class:`~rled_control.arm.model.ArmModel` they name.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rled_control.commands.argument_types import finite_number
from rled_control.errors import RLEDControlError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

#: Default of ``--gravity`` [m/s²].
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
#: Default of ``--task-axes``.
DEFAULT_TASK_AXES = "xyz"


class ArmOptionsError(RLEDControlError, ValueError):
    """The arm options on the command line do not fit together (names the options)."""


def joint_value(text: str) -> tuple[str, float]:
    """``--lock JOINT=VALUE`` as ``(joint, value)``; an :mod:`argparse` type."""
    name, separator, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not separator or not name or not math.isfinite(number):
        raise argparse.ArgumentTypeError(
            f"expected JOINT=VALUE with a finite value [rad or m], got {text!r}"
        )
    return name, number


def add_arm_arguments(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    *,
    required: bool = True,
    positional: bool = False,
    tip: bool = True,
    tip_required: bool = True,
    dynamics: bool = True,
) -> None:
    """Declare the options that name an arm.

    ``--task-axes`` and ``--gravity`` stay ``None`` when not given (their defaults,
    :data:`DEFAULT_TASK_AXES` and :data:`DEFAULT_GRAVITY`, are applied by
    :func:`arm_from_arguments`), so that a command can tell whether they were given.

    Args:
        parser: the command's parser, or one of its argument groups.
        required: whether one of ``--urdf`` / ``--robot`` (or the positional URDF) must be
            given; argparse then reports "one of the arguments ... is required".
        positional: also accept the URDF as a positional argument (an alias of ``--urdf``).
        tip: declare ``--tip``, ``--task-axes`` and ``--lock`` (commands that load a chain).
        tip_required: with ``tip``, whether argparse requires ``--tip``.
        dynamics: declare ``--gravity`` and ``--package-dir`` (commands that use the
            dynamics or the meshes).
    """
    source = parser.add_mutually_exclusive_group(required=required)
    if positional:
        source.add_argument(
            "urdf_file", nargs="?", type=Path, metavar="URDF", help="URDF file (same as --urdf)"
        )
    source.add_argument("--urdf", type=Path, default=None, metavar="PATH", help="URDF file")
    source.add_argument(
        "--robot", default=None, metavar="NAME", help="example-robot-data robot name"
    )
    if not tip:
        return
    parser.add_argument(
        "--tip",
        required=tip_required,
        default=None,
        metavar="FRAME",
        help="tip link or joint (see `rled-control frames`)",
    )
    parser.add_argument(
        "--task-axes", default=None, metavar="AXES", help="task axes, e.g. xy (default xyz)"
    )
    parser.add_argument(
        "--lock",
        action="append",
        type=joint_value,
        default=[],
        metavar="JOINT=VALUE",
        help="lock a joint at a value [rad or m] (repeatable)",
    )
    if not dynamics:
        return
    parser.add_argument(
        "--gravity",
        type=finite_number,
        nargs=3,
        metavar=("GX", "GY", "GZ"),
        default=None,
        help="gravity in the base frame [m/s²] (default 0 0 -9.81)",
    )
    parser.add_argument(
        "--package-dir",
        action="append",
        default=None,
        metavar="DIR",
        help="with --urdf: a folder holding the packages of package:// meshes (repeatable)",
    )


def urdf_from_arguments(args: argparse.Namespace) -> Path | None:
    """The URDF file the options name (``--urdf``, the positional alias, or ``--robot``'s).

    Returns ``None`` when none of them is given.

    Raises:
        UnknownRobotError: ``--robot`` names no example-robot-data robot (lists the names).
    """
    robot = getattr(args, "robot", None)
    if robot is not None:
        from rled_control.arm.model import example_robot_data_urdf

        return example_robot_data_urdf(robot)[0]
    path: Path | None = getattr(args, "urdf", None) or getattr(args, "urdf_file", None)
    return path


def arm_from_arguments(args: argparse.Namespace) -> ArmModel:
    """Load the arm the options of :func:`add_arm_arguments` name.

    Raises:
        ArmOptionsError: no arm named, no ``--tip``, or ``--package-dir`` with ``--robot``
            (an example-robot-data robot brings its own meshes).
        UnknownRobotError, UrdfNotFoundError, UnknownFrameError, ...: see
            :class:`~rled_control.arm.model.ArmModel`.
    """
    from rled_control.arm.model import ArmModel

    if getattr(args, "tip", None) is None:
        raise ArmOptionsError("give the tip frame with --tip FRAME (see `rled-control frames`)")
    gravity = getattr(args, "gravity", None)
    options: dict[str, Any] = {
        "tip": args.tip,
        "task_axes": args.task_axes if args.task_axes is not None else DEFAULT_TASK_AXES,
        "locked_joints": dict(args.lock) or None,
        "gravity": tuple(gravity) if gravity is not None else DEFAULT_GRAVITY,
    }
    package_dirs = getattr(args, "package_dir", None)
    if args.robot is not None:
        if package_dirs:
            raise ArmOptionsError(
                "--package-dir applies to --urdf; an example-robot-data robot (--robot) "
                "brings its own meshes"
            )
        return ArmModel.from_example_robot_data(args.robot, **options)
    path = urdf_from_arguments(args)
    if path is None:
        raise ArmOptionsError("name the arm: --urdf PATH or --robot NAME")
    return ArmModel.from_urdf(path, package_dirs=package_dirs, **options)
