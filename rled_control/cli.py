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
    "sweep": ("sweep", "run many scenarios (Monte-Carlo or grid) on Dask: table and report"),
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


def _os_error_message(error: OSError) -> str:
    """One line for a file-system error: the system's reason and the path."""
    reason = error.strerror or str(error)
    return f"{reason}: '{error.filename}'" if error.filename else reason


def _plugins_named(argv: Sequence[str] | None) -> list[str]:
    """The values of every ``--plugin`` option on the command line, in order.

    Read before the parser is built: a plug-in's controllers must be registered by then, since
    they are choices of ``--controller`` and ``--controllers``.
    """
    words = list(sys.argv[1:] if argv is None else argv)
    found = []
    for index, word in enumerate(words):
        if word == "--":
            break
        if word == "--plugin" and index + 1 < len(words):
            found.append(words[index + 1])
        elif word.startswith("--plugin="):
            found.append(word.removeprefix("--plugin="))
    return found


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code.

    Plug-ins named by ``--plugin`` are imported first (:mod:`rled_control.config.plugins`).

    Exit codes: 0 done (``run``: the target was reached); 1 the closed loop diverged or the
    solver stalled (``run``); 2 bad input: a usage, config, model, record-size or
    file-system error, printed as one line; 3 the run ended without reaching its target
    (``run``, with a warning); 130 interrupted by Ctrl-C (SIGINT) and 143 by SIGTERM
    (128 + the signal number; ``run`` first writes the partial record).
    """
    from rled_control.commands.signals import exit_status, interrupting_signal, stop_on_sigterm
    from rled_control.config.plugins import load_plugins
    from rled_control.errors import RLEDControlError

    try:  # a plug-in (named, or an installed one's entry point) that fails: one line, exit 2
        load_plugins(_plugins_named(argv))
        parser = build_parser()
    except RLEDControlError as error:
        print(f"rled-control: error: {error}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    restore = stop_on_sigterm()
    try:
        return int(args._module.run(args))
    except KeyboardInterrupt as interrupt:  # before RLEDControlError: some are both
        stop = interrupting_signal(interrupt)
        print(f"rled-control {args.command}: interrupted by {stop.name}", file=sys.stderr)
        return exit_status(stop)
    except RLEDControlError as error:
        print(f"rled-control {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"rled-control {args.command}: error: {_os_error_message(error)}", file=sys.stderr)
        return 2
    finally:
        restore()


if __name__ == "__main__":
    sys.exit(main())
