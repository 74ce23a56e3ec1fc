"""Command-line interface: ``rled-control <command> ...``.

Each command lives in its own module under :mod:`rled_control.commands`, which provides
``add_arguments(parser)`` and ``run(args) -> int``. This module only wires them into
:mod:`argparse` and imports a command's module when that command is asked for (so that
``rled-control --help`` stays fast and one command's heavy imports do not slow another).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

#: command name -> (module under rled_control.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("info", "load an arm and print its model summary"),
    "regressor": ("regressor", "derive the kinematic regressor Y_J of a URDF chain"),
    "run": ("run", "simulate a scenario (YAML config) and write its summary and figures"),
    "compare": ("compare", "run several controllers on one scenario and write a comparison"),
    "check": ("check", "the paper's stability conditions and the local test for a scenario"),
    "play": ("play", "play a saved result in a live meshcat viewer"),
    "export": ("export", "export a saved result as a self-contained HTML playback"),
    "frames": ("frames", "list the frames of a URDF that may serve as tip"),
}


def _available_commands() -> dict[str, tuple[str, str]]:
    available = {}
    for name, (module, help_text) in COMMANDS.items():
        if importlib.util.find_spec(f"rled_control.commands.{module}") is not None:
            available[name] = (module, help_text)
    return available


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one sub-parser per available command."""
    parser = argparse.ArgumentParser(
        prog="rled-control",
        description="SP-ID regulation of RLED robot arms with uncertain kinematics.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in _available_commands().items():
        module = importlib.import_module(f"rled_control.commands.{module_name}")
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(command_parser)
        command_parser.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    from rled_control.errors import RLEDControlError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._module.run(args))
    except RLEDControlError as error:
        print(f"rled-control {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rled-control {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
