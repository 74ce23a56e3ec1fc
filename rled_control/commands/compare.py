"""``rled-control compare``: several controllers on one scenario, a table and overlay figures.

``rled-control compare CONFIG --controllers spid adaptive_jacobian_cascade approximate_jacobian
ta_pd --out DIR`` (or the any-arm options of ``run`` instead of CONFIG) runs each controller on
the same plant, initial state, target and initial estimates (:func:`rled_control.compare`;
each baseline's gains by its rule from the scenario's SP-ID ones) and writes, under ``DIR``:

* ``comparison.md`` — per controller: reached or not and why, settling time to 1 mm, final
  error, overshoot, peak current and voltage, ∫Σ|u_j I_j| dt, voltage-saturated fraction (the
  oracle ``ta_pd`` marked as reading the true model);
* ``error_norm.png``, ``current_error.png``, ``voltage.png`` — the overlays of
  :mod:`rled_control.analysis.comparison_figures`;
* ``<controller>/scenario.yaml``, ``result.npz``, ``summary.json`` — each run, repeatable
  with ``rled-control run``.

The table is printed too. Exit status 0 when the comparison is written (whatever the runs
show: a run that diverges is a row of the table), 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rled_control.commands.argument_types import horizon_seconds
from rled_control.commands.scenario_options import (
    add_scenario_arguments,
    controller_names,
    scenario_from_arguments,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    from rled_control.config.registry import compared_controllers

    compared = compared_controllers()
    add_scenario_arguments(parser)
    parser.add_argument(
        "--controllers",
        nargs="+",
        choices=controller_names(),
        default=list(compared),
        metavar="NAME",
        help=f"the controllers, in the table's order (default: {' '.join(compared)}; "
        f"registered: {', '.join(controller_names())})",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/<name>_comparison/)"
    )
    parser.add_argument(
        "--horizon", type=horizon_seconds, default=None, help="override the horizon [s]"
    )
    parser.add_argument("--no-figures", action="store_true", help="write the table only")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    """Build the scenario, run every controller, write the comparison.

    Returns:
        0 once the comparison is written.
    """
    from rled_control.analysis.comparison import compare
    from rled_control.commands.paths import output_folder
    from rled_control.commands.run import SUMMARY_FILE, run_summary

    scenario, default_name = scenario_from_arguments(args)
    if args.horizon is not None:
        scenario = scenario.model_copy(update={"horizon": float(args.horizon)})
    out_dir: Path = args.out if args.out is not None else Path("out") / f"{default_name}_comparison"
    output_folder(out_dir)  # before the runs, so that a bad --out loses nothing computed
    comparison = compare(
        scenario, tuple(args.controllers), progress=False if args.no_progress else None
    )
    written = comparison.write(out_dir, figures=not args.no_figures)
    for entry in comparison.entries:
        if entry.result is not None:
            summary_file = out_dir / entry.controller / SUMMARY_FILE
            summary = run_summary(entry.result)
            summary_file.write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
            written.append(summary_file)
    print(comparison.to_markdown())
    print(f"wrote {len(written)} files to {out_dir}/ (the table: {out_dir / 'comparison.md'})")
    return 0
