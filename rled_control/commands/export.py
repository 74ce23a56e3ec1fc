"""``rled-control export RESULT.npz FILE``: a saved result as a self-contained HTML playback.

The file plays the animation offline (meshcat's play/pause/time controls), with the robot,
the target, the true and the believed tip and their paths; it requests nothing from the
network. See :func:`rled_control.viz.to_html`. A run that followed a reference path (its
recorded scenario's ``controller.reference_path``) also shows the path as a ghost arm.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rled_control.commands.paths import OutputPathError, check_output_file

if TYPE_CHECKING:
    from rled_control.controllers.parts.reference_path import JointTrajectory
    from rled_control.results.result import SimulationResult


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


def saved_path(result: SimulationResult) -> JointTrajectory | None:
    """The joint path the saved run followed (its recorded ``controller.reference_path``).

    Re-read from the record's scenario YAML (:func:`rled_control.results.path_note.
    recorded_path`); ``None`` for a run without one: the playback then draws no ghost.
    """
    from rled_control.results.path_note import recorded_path

    path = recorded_path(result.record)
    return None if path is None else path.trajectory


def run(args: argparse.Namespace) -> int:
    """Load the result, write the HTML, print its path and size."""
    from rled_control.results.result import SimulationResult
    from rled_control.viz import to_html

    result = SimulationResult.load(args.result)
    check_output_file(args.html, "HTML file")
    try:
        path = to_html(
            result,
            args.html,
            fps=args.fps,
            speed=args.speed,
            planned_path=saved_path(result),
        )
    except OSError as error:
        raise OutputPathError(args.html, "HTML file", error.strerror or str(error)) from None
    size = path.stat().st_size / 1e6
    print(f"wrote {path} ({size:.1f} MB)")
    return 0
