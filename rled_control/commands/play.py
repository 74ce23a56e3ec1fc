"""``rled-control play RESULT.npz``: play a saved result in a live meshcat viewer.

Starts a meshcat server (a child process), prints the URL it really listens on, and serves
the animation until Ctrl-C, or with ``--once`` until a browser has watched it once. The
server is stopped, by its process id, on every way out. See :func:`rled_control.viz.play`.
A run that followed a reference path also shows it as a ghost arm (as ``export`` does).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rled_control.commands.argument_types import port, positive_number
from rled_control.commands.export import add_playback_arguments, saved_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    parser.add_argument("result", type=Path, help="a result file written by `rled-control run`")
    add_playback_arguments(parser)
    parser.add_argument(
        "--port",
        type=port,
        default=None,
        help="web port (default: the first free one from 7000 on; a busy one is an error)",
    )
    add_host_argument(parser)
    parser.add_argument("--open", action="store_true", help="open the page in a browser")
    parser.add_argument(
        "--once",
        action="store_true",
        help="exit once a browser has opened the page and the animation has played",
    )
    parser.add_argument(
        "--browser-timeout",
        type=positive_number,
        default=None,
        metavar="SECONDS",
        help="with --once: give up if no browser opens the page within SECONDS",
    )


def add_host_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--host`` option of the commands that start a live viewer."""
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        metavar="ADDR",
        help="address the viewer's web port listens on (default 127.0.0.1: this machine only; "
        "0.0.0.0: every IPv4 interface, so other hosts can open the page)",
    )


def run(args: argparse.Namespace) -> int:
    """Serve the result; return 0 when done (Ctrl-C is handled by the CLI: exit 130)."""
    from rled_control.results.result import SimulationResult
    from rled_control.viz import play

    result = SimulationResult.load(args.result)
    play(
        result,
        fps=args.fps,
        speed=args.speed,
        port=args.port,
        host=args.host,
        open_browser=args.open,
        once=args.once,
        browser_timeout=args.browser_timeout,
        planned_path=saved_path(result),
    )
    return 0
