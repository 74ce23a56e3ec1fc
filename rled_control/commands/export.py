"""``rled-control export RESULT.npz FILE``: a saved result as a self-contained HTML playback.

The file plays the animation offline (meshcat's play/pause/time controls), with the robot,
the target, the true and the believed tip and their paths; it requests nothing from the
network. See :func:`rled_control.viz.to_html`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rled_control.commands.paths import OutputPathError, check_output_file


def add_playback_arguments(parser: argparse.ArgumentParser) -> None:
    """The frame-rate and speed options shared by ``export`` and ``play``."""
    parser.add_argument(
        "--fps", type=float, default=30.0, help="animation frames per second (default 30)"
    )
    parser.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="speed factor: the animation lasts horizon / speed seconds (default 1, real time)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    parser.add_argument("result", type=Path, help="a result file written by `rled-control run`")
    parser.add_argument("html", type=Path, help="the HTML file to write")
    add_playback_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Load the result, write the HTML, print its path and size."""
    from rled_control.results.result import SimulationResult
    from rled_control.viz import to_html

    result = SimulationResult.load(args.result)
    check_output_file(args.html, "HTML file")
    try:
        path = to_html(result, args.html, fps=args.fps, speed=args.speed)
    except OSError as error:
        raise OutputPathError(args.html, "HTML file", error.strerror or str(error)) from None
    size = path.stat().st_size / 1e6
    print(f"wrote {path} ({size:.1f} MB)")
    return 0
