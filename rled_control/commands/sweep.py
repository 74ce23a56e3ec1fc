"""``rled-control sweep``: run many scenarios (Monte-Carlo or grid) on Dask, table and report.

Three ways to say what to sweep:

* ``rled-control sweep SPEC.yaml``: a sweep spec (see :mod:`rled_control.sweep.spec`);
* ``rled-control sweep CONFIG [CONFIG ...]``: scenario files, each a base;
* ``rled-control sweep --robot NAME | --urdf PATH --tip FRAME [--target X ...]``: any arm,
  with the arm options of ``rled-control run`` (``--task-axes``, ``--lock``, ``--gravity``,
  ``--package-dir``, ``--q0``).

and the axes of the common case: ``--seeds N`` (seeds 1..N), ``--kinematic-error E [E ...]``,
``--actuator-error E [E ...]``, ``--targets K``, ``--mode continuous sampled``, ``--engine
pinocchio mujoco`` (the grid axis ``plant.engine``),
``--controllers NAME [NAME ...]`` (each derived from the SP-ID base after the error redraw, as
``compare`` does; ``--plugin PATH_OR_MODULE`` imports a plug-in here and on every worker);
fixed changes with ``--horizon H``, ``--time-limit S`` (``simulation.max_wall_time``) and
``--set PATH=VALUE`` (any scenario field, e.g. ``controller.gains.k_p=150``); ``--no-collisions``
skips the self-collision check. Options given with a spec replace the spec's values.

Writes ``runs.jsonl`` (as runs finish), ``runs.parquet``, ``spec.yaml``, ``report.md`` and its
figures to ``--out`` (default ``out/sweeps/<name>/``). Running the same sweep into the same
folder resumes it. Ctrl-C keeps every finished run (exit 130; SIGTERM: 143). Where the runs go:
``--workers N`` local worker processes (default one per core; ``--workers 1`` runs in this
process, without Dask), or ``--scheduler tcp://HOST:PORT`` for an existing Dask cluster.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from rled_control.commands.argument_types import add_plugin_argument, assignment
from rled_control.commands.arm_options import (
    DEFAULT_GRAVITY,
    DEFAULT_TASK_AXES,
    add_arm_arguments,
)
from rled_control.errors import RLEDControlError
from rled_control.support.safe_yaml import YAMLAliasError, load_yaml

#: The spec fields the axis options set.
_AXIS_OPTIONS = (
    "seeds",
    "kinematic_error",
    "actuator_error",
    "targets",
    "targets_seed",
    "mode",
    "controllers",
)


class SweepUsageError(RLEDControlError, ValueError):
    """The command line names no base, or mixes a spec with bases, or a --set is malformed."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    parser.add_argument(
        "files", type=Path, nargs="*", help="a sweep spec, or scenario files (each one base)"
    )
    arm = parser.add_argument_group("any arm as a base (the options of `rled-control run`)")
    add_arm_arguments(arm, required=False, tip_required=False)
    arm.add_argument("--target", type=float, nargs="+", default=None, metavar="X", help="X_d [m]")
    arm.add_argument("--q0", type=float, nargs="+", default=None, help="start joints")
    arm.add_argument(
        "--no-composite", action="store_true",
        help="the paper's kinematic law (12) without the composite term (Gamma = 0)",
    )  # fmt: skip
    axes = parser.add_argument_group("axes")
    axes.add_argument("--seeds", type=int, default=None, help="seeds 1..N of the drawn estimates")
    axes.add_argument(
        "--kinematic-error", type=float, nargs="+", default=None, metavar="E",
        help="relative error levels of the initial link-length estimates (e.g. 0 0.1 0.2)",
    )  # fmt: skip
    axes.add_argument(
        "--actuator-error", type=float, nargs="+", default=None, metavar="E",
        help="relative error levels of the initial L, R, K_E, K_N estimates",
    )  # fmt: skip
    axes.add_argument("--targets", type=int, default=None, help="K reachable targets per base")
    axes.add_argument("--targets-seed", type=int, default=None, help="seed of the targets")
    axes.add_argument(
        "--mode", nargs="+", choices=("continuous", "sampled"), default=None, help="modes"
    )
    axes.add_argument(
        "--controllers", nargs="+", default=None, metavar="NAME",
        help="run each controller on every point, derived from the SP-ID base after the error "
        "axes redraw its estimates (as compare does)",
    )  # fmt: skip
    add_plugin_argument(parser)
    parser.add_argument(
        "--engine", nargs="+", choices=("pinocchio", "mujoco"), default=None,
        help="plant engines (the grid axis plant.engine; a mujoco run of a continuous-mode "
        "scenario is sampled, as with `run --engine mujoco`, unless --mode says otherwise)",
    )  # fmt: skip
    parser.add_argument("--horizon", type=float, default=None, help="horizon of every run [s]")
    parser.add_argument(
        "--set", type=assignment, action="append", default=[], metavar="PATH=VALUE",
        dest="overrides", help="set a scenario field in every run (YAML value), repeatable",
    )  # fmt: skip
    parser.add_argument(
        "--time-limit", type=float, default=None, metavar="SECONDS",
        help="wall time a run's simulation may take (--set simulation.max_wall_time=SECONDS); "
        "without it only the deterministic budget simulation.max_evaluations_per_second applies",
    )  # fmt: skip
    parser.add_argument(
        "--no-collisions", action="store_true",
        help="do not check the runs for self-collisions (saves loading and checking meshes)",
    )  # fmt: skip
    parser.add_argument("--name", default=None, help="the sweep's name")
    parser.add_argument("--out", type=Path, default=None, help="output folder")
    where = parser.add_argument_group("where the runs go")
    where.add_argument(
        "--workers", type=int, default=None,
        help="local worker processes (default: one per core); 1 runs in this process",
    )  # fmt: skip
    where.add_argument("--scheduler", default=None, help="an existing Dask scheduler's address")
    where.add_argument(
        "--scheduler-timeout", type=float, default=None,
        help="seconds to wait for the scheduler (default 10)",
    )  # fmt: skip
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-report", action="store_true", help="no report.md and figures")


def _is_spec(path: Path) -> bool:
    try:
        data = load_yaml(path.read_text(encoding="utf-8"))
    except YAMLAliasError:
        return True  # refused by the spec loader, with its message, before anything runs
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(data, dict) and "bases" in data


def spec_from_arguments(args: argparse.Namespace) -> Any:
    """The :class:`~rled_control.sweep.spec.SweepSpec` the command line asks for.

    Raises:
        SweepUsageError: no base, a spec mixed with other bases, or several specs.
        SweepSpecError: the spec (or what the options make of it) is invalid.
    """
    from rled_control.sweep.spec import SweepSpec, load_sweep_spec

    specs = [path for path in args.files if path.is_file() and _is_spec(path)]
    configs = [path for path in args.files if path not in specs]
    arm = args.robot is not None or args.urdf is not None
    if specs and (len(specs) > 1 or configs or arm):
        raise SweepUsageError(
            "give one sweep spec, or scenario files and/or an arm (--robot/--urdf), not both"
        )
    data: dict[str, Any] = {}
    if specs:
        data = load_sweep_spec(specs[0]).model_dump(exclude_none=True)
    else:
        data["bases"] = [{"config": path} for path in configs]
        if arm:
            if args.tip is None:
                raise SweepUsageError("with --urdf/--robot, also give --tip")
            base = {
                "robot": args.robot,
                "urdf": args.urdf,
                "tip": args.tip,
                "target": args.target,
                "task_axes": args.task_axes if args.task_axes is not None else DEFAULT_TASK_AXES,
                "gravity": tuple(args.gravity) if args.gravity is not None else DEFAULT_GRAVITY,
                "q0": args.q0,
                "locked_joints": dict(args.lock),
                "composite": not args.no_composite,
            }
            if args.package_dir:
                base["package_dirs"] = list(args.package_dir)
            data["bases"].append(base)
        if not data["bases"]:
            raise SweepUsageError(
                "say what to sweep: a spec (rled-control sweep spec.yaml), scenario files "
                "(rled-control sweep configs/paper_case1.yaml --seeds 10 --kinematic-error 0.2) "
                "or an arm (--robot ur5 --tip tool0 --targets 5 --seeds 10 ...)"
            )
    for name in _AXIS_OPTIONS:
        if getattr(args, name) is not None:
            data[name] = getattr(args, name)
    if args.plugins:
        data["plugins"] = [*data.get("plugins", ()), *args.plugins]
    if args.engine is not None:  # an axis of the grid (the spec's grid: plant.engine)
        data["grid"] = {**dict(data.get("grid") or {}), "plant.engine": list(args.engine)}
    overrides = dict(data.get("overrides") or {})
    if args.horizon is not None:
        overrides["horizon"] = args.horizon
    if args.time_limit is not None:
        overrides["simulation.max_wall_time"] = args.time_limit
    overrides.update(dict(args.overrides))
    data["overrides"] = overrides
    if args.no_collisions:
        data["collisions"] = False
    for name in ("name", "out"):
        if getattr(args, name) is not None:
            data[name] = getattr(args, name)
    return SweepSpec.from_dict(data, source="command line" if not specs else str(specs[0]))


def run(args: argparse.Namespace) -> int:
    """Plan, run and report the sweep.

    Returns:
        0 when every run has a row; 130 / 143 when interrupted by SIGINT / SIGTERM (the
        finished rows are kept, the interrupted run is not recorded: a resume runs it).

    Raises:
        SweepExtraMissingError: the sweep extra is not installed (checked first).
    """
    from rled_control.commands.paths import output_folder
    from rled_control.commands.signals import exit_status, interrupting_signal
    from rled_control.sweep.engine import SCHEDULER_TIMEOUT, connect, run_sweep
    from rled_control.sweep.extra import check_sweep_extra
    from rled_control.sweep.report import headline_tables, markdown_table
    from rled_control.sweep.rows import INTERRUPTED, STATUSES
    from rled_control.sweep.storage import TABLE_FILE, read_table

    check_sweep_extra()  # before anything runs: the table needs it after the last run
    if args.workers is not None and args.workers < 1:
        raise SweepUsageError(f"--workers must be >= 1, got {args.workers}")
    spec = spec_from_arguments(args)
    folder = output_folder(spec.out_dir)
    client = None
    if args.scheduler is not None:
        client = connect(args.scheduler, args.scheduler_timeout or SCHEDULER_TIMEOUT)
    progress = not args.no_progress
    print(f"rled-control sweep: {spec.sweep_name} → {folder}/", file=sys.stderr)
    try:
        table = run_sweep(
            spec, client, workers=args.workers, progress=progress, report=not args.no_report
        )
    except KeyboardInterrupt as interrupt:
        stop = interrupting_signal(interrupt)
        if not (folder / TABLE_FILE).is_file():  # stopped while planning: nothing ran
            raise
        table = read_table(folder)
        done = int((table["status"] != INTERRUPTED).sum())
        print(
            f"rled-control sweep: interrupted by {stop.name}; {done} of {len(table)} runs "
            f"finished and kept in {folder / TABLE_FILE}; run the same command again to resume",
            file=sys.stderr,
        )
        return exit_status(stop)
    finally:
        if client is not None:
            client.close()
    counts = ", ".join(
        f"{int((table['status'] == status).sum())} {status}"
        for status in STATUSES
        if (table["status"] == status).any()
    )
    print(f"{len(table)} runs: {counts}")
    for title, by, headline in headline_tables(table, table.attrs.get("axes", [])):
        print(f"\nsuccess {title}:")
        print(markdown_table(headline, by))
    names = "runs.parquet, spec.yaml" + ("" if args.no_report else ", report.md")
    print(f"\nwrote {names} to {folder}/")
    return 0
