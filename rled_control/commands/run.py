"""``rled-control run``: simulate a scenario and write its summary, trajectory, figures.

Two ways to say what to run:

* ``rled-control run CONFIG``: a scenario YAML file (see ``configs/``);
* ``rled-control run --robot NAME | --urdf PATH --tip FRAME --target X [Y [Z]]``: any arm
  without a config file; motors, damping, gains and the start configuration follow the
  documented rules of :mod:`rled_control.design.from_arm` and :mod:`rled_control.design.defaults`,
  and ``--kinematic-error`` / ``--actuator-error`` draw seeded wrong initial estimates
  (:mod:`rled_control.commands.scenario_options`).

``--controller NAME`` runs another registered controller (``adaptive_jacobian_cascade``,
``approximate_jacobian``, ``ta_pd``, ...) on the same scenario, its gains by its rule from the
scenario's SP-ID ones.

Writes, under ``--out`` (default ``out/<config stem>/`` or ``out/<robot>_<tip>/``):

* ``scenario.yaml`` — the scenario that was run, complete: ``rled-control run`` on it repeats
  the run exactly,
* ``summary.json`` — the key figures of :func:`run_summary`,
* ``result.npz`` — the trajectory (:meth:`SimulationResult.save`; read it back with
  :meth:`SimulationResult.load`),
* the PNG figures of :func:`rled_control.results.figures.save_figures`.

``--html FILE`` also exports a self-contained HTML playback and ``--view`` plays the run in a
live meshcat viewer (both from :mod:`rled_control.viz`; when the controller follows a planned
joint path, both draw it as a ghost arm, :mod:`rled_control.viz.planned_path`). If the closed
loop diverges (or the solver stalls), the time and state are printed, the partial trajectory
and its figures are still written, and the exit code is 1.

With CONFIG, ``--mode``, ``--q0``, ``--target`` and ``--gravity`` change the config's scenario
(simulation mode, start joints, X_d, the true arm's gravity) and the written
``scenario.yaml`` records the change; the other arm options are refused, since the config
states its arm, estimates and bounds for its own tip and task axes
(:mod:`rled_control.commands.scenario_options`).

Before anything is written, the output folder, the ``--html`` file and the size of the
record (:mod:`rled_control.results.record_size`) are checked: a problem is a one-line error, exit
status 2. Interrupted (Ctrl-C, or SIGTERM), the run writes the record computed so far
(``result.npz``, ``summary.json`` with ``interrupted: {time, signal}``, then the figures),
and exits 130 (SIGINT) or 143 (SIGTERM); see :mod:`rled_control.commands.signals`. That
holds in every phase: while setting up, simulating and recording, the signal stops the run
at once and what was computed is kept; once the record is complete (the end of the
integration, or of the recording) the signal waits, with a notice, until ``result.npz`` and
``summary.json`` are written, and the exit status is then 130 / 143
(:mod:`rled_control.support.interrupts`; a second signal stops at once, losing the record being
written). The figures stop at once (the record is on disk by then).

Exit status: 0 the target was reached; :data:`NOT_REACHED` (3) the run ended without
reaching it (a warning says why); 1 the loop diverged or the solver stalled; 2 bad input (a
usage, config, model, size or file-system error, one line); 130 / 143 interrupted by SIGINT /
SIGTERM after writing the partial record.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.commands.argument_types import horizon_seconds
from rled_control.commands.paths import (
    OutputPathError,
    check_output_file,
    output_folder,
    write_text,
)
from rled_control.commands.play import add_host_argument
from rled_control.commands.run_summary import TOLERANCE, format_summary, run_summary
from rled_control.commands.scenario_options import (
    UsageError,
    add_scenario_arguments,
    apply_config_overrides,
    config_source,
    scenario_from_arguments,
)
from rled_control.commands.signals import exit_status, interrupting_signal
from rled_control.errors import (
    SimulationDivergedError,
    SimulationInterruptedError,
    SimulationStalledError,
)
from rled_control.support.interrupts import hold_signals, interruptible

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.results.record_size import RecordSize
    from rled_control.results.result import SimulationResult
    from rled_control.scenario import ResolvedScenario

#: Exit status of a run that ends without reaching its target (0: reached, 1: diverged or
#: stalled, 2: bad input).
NOT_REACHED = 3
#: File name of the trajectory inside the output folder.
RESULT_FILE = "result.npz"
#: File name of the summary inside the output folder.
SUMMARY_FILE = "summary.json"
#: File name of the scenario that was run, inside the output folder.
SCENARIO_FILE = "scenario.yaml"
#: What a run says when a stop signal arrives while its record is completed or written.
HELD_NOTICE = (
    "rled-control run: {signal} received while the record is completed and written; "
    "stopping once it is (a second signal stops at once, losing it)"
)

__all__ = [
    "NOT_REACHED",
    "UsageError",
    "add_arguments",
    "apply_config_overrides",
    "format_summary",
    "run",
    "run_summary",
    "scenario_from_arguments",
    "write_outputs",
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    add_scenario_arguments(parser, controller=True)
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/<scenario name>/)"
    )
    parser.add_argument(
        "--html", type=Path, default=None, help="also export a self-contained HTML playback"
    )
    parser.add_argument(
        "--view", action="store_true", help="play the result in a live meshcat viewer"
    )
    add_host_argument(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--no-figures", action="store_true", help="write the summary and trajectory only"
    )
    parser.add_argument(
        "--horizon",
        type=horizon_seconds,
        default=None,
        help="override the scenario's horizon [s]",
    )


def write_outputs(
    result: SimulationResult,
    out_dir: Path,
    figures: bool = True,
    extra: dict[str, dict[str, Any]] | None = None,
    arm: ArmModel | None = None,
) -> tuple[dict[str, Any], list[Path]]:
    """Write ``result.npz``, ``summary.json`` and the PNG figures (unless ``figures`` is false).

    The figures come last, and ``summary.json`` is written again with their names: an
    interrupt while plotting costs only figures (inside a hold of the stop signals, the
    figures are an :func:`~rled_control.support.interrupts.interruptible` region). Every file is
    written to a temporary name and renamed once complete: a full disk leaves no cut-short
    file. ``extra`` entries are merged into the summary's entries of the same name (the
    command's ``interrupted.signal``, say). ``arm`` (the resolved scenario's) spares the
    summary reloading the URDF.

    Raises:
        OutputPathError: a file cannot be written (the system's reason).
    """
    from rled_control.results.figures import save_figures

    output_folder(out_dir)
    try:
        files = [result.save(out_dir / RESULT_FILE)]
    except OSError as error:
        raise OutputPathError(
            out_dir / RESULT_FILE, "result file", error.strerror or str(error)
        ) from None
    summary = run_summary(result, arm=arm)
    for key, entries in (extra or {}).items():
        summary[key] = {**(summary.get(key) or {}), **entries}
    summary_path = out_dir / SUMMARY_FILE

    def write_summary() -> None:
        summary["files"] = [path.name for path in files]
        text = json.dumps(summary, indent=2, allow_nan=True) + "\n"
        write_text(summary_path, text, "summary file")

    write_summary()
    if figures:
        try:
            with interruptible():  # the record is written: an interrupt costs only figures
                files.extend(save_figures(result, out_dir))
        except OSError as error:
            raise OutputPathError(out_dir, "figures", error.strerror or str(error)) from None
        write_summary()
    files.append(summary_path)
    return summary, files


def _size_of(resolved: ResolvedScenario) -> RecordSize:
    """The record size of the resolved scenario's run, checked against the memory available.

    Raises:
        RecordTooLargeError: it would not fit (see :mod:`rled_control.results.record_size`).
    """
    from rled_control.results.record_size import available_memory, check_record_size
    from rled_control.simulation.run import record_size

    settings = resolved.scenario.simulation.settings()
    horizon = float(resolved.scenario.horizon)
    size = record_size(resolved.plant(), resolved.controller(), horizon, settings)
    check_record_size(
        size, horizon=horizon, output_rate=settings.output_rate, available=available_memory()
    )
    return size


def _check_horizon_option(horizon: float, scenario: Any) -> None:
    """Refuse a ``--horizon`` whose sample counts at the scenario's rates no run can count.

    Raises:
        UsageError: a count above :data:`~rled_control.integration.settings.MAX_SAMPLES`
            (:func:`~rled_control.integration.settings.check_sample_counts`); the message names
            ``--horizon``, its value and the longest horizon that fits.
    """
    from rled_control.errors import SampleCountError
    from rled_control.integration.settings import check_sample_counts

    try:
        check_sample_counts(horizon, scenario.simulation.settings())
    except SampleCountError as error:
        raise UsageError(f"--horizon {horizon:g}: {error.requirement}") from None


def _report_interrupted(
    error: SimulationInterruptedError, out_dir: Path, args: argparse.Namespace
) -> int:
    """Write the partial record of an interrupted run; return 130 (SIGINT) or 143 (SIGTERM)."""
    stop = interrupting_signal(error)
    horizon = error.result.record.horizon if error.result is not None else None
    print(
        f"rled-control run: interrupted by {stop.name} at t = {error.time:.6g} s"
        + (f" of {horizon:g} s" if horizon else "")
        + "; writing the partial record",
        file=sys.stderr,
        flush=True,
    )
    if error.result is not None:
        extra = {"interrupted": {"time": float(error.time), "signal": stop.name}}
        summary, files = write_outputs(error.result, out_dir, not args.no_figures, extra)
        print(format_summary(summary))
        print(f"partial record written to {out_dir}/ ({len(files)} files)", file=sys.stderr)
    return exit_status(stop)


def run(args: argparse.Namespace) -> int:
    """Load or build the scenario, simulate, report.

    Returns:
        0 when the target is reached, :data:`NOT_REACHED` (3) when the run ends without
        reaching it (a warning names the reason), 1 when the loop diverged or the solver
        stalled, 130 / 143 when interrupted by SIGINT / SIGTERM (in these three cases after
        writing the partial record). Errors are raised (the CLI prints them, exit 2).
    """
    from rled_control.scenario import simulate

    scenario, default_name = scenario_from_arguments(args)
    if args.horizon is not None:
        _check_horizon_option(float(args.horizon), scenario)
        scenario = scenario.model_copy(update={"horizon": float(args.horizon)})
    source = config_source(args) if args.config is not None else None
    # every check before anything is written: the model (reach, inertias), the record's size,
    # the output folder and the --html file
    resolved = scenario.resolve(source=source)
    size = _size_of(resolved)
    if args.html is not None:
        check_output_file(args.html, "HTML file (--html)")
    out_dir = output_folder(args.out if args.out is not None else Path("out") / default_name)
    scenario_path = write_text(out_dir / SCENARIO_FILE, scenario.to_yaml(), "scenario file")
    config = resolved.scenario.simulation
    print(
        f"rled-control run: simulating {scenario.name or default_name}: "
        f"{resolved.scenario.horizon:g} s, {config.mode}; {size.samples:,} output samples "
        f"({size.record_bytes / 1e6:.3g} MB) to {out_dir}/; Ctrl-C stops and keeps them",
        file=sys.stderr,
        flush=True,
    )
    progress = False if args.no_progress else None
    # Ctrl-C / SIGTERM stop at once while simulating and keep what was computed; once the
    # record is complete, they wait until it is written (rled_control.support.interrupts)
    with hold_signals(HELD_NOTICE, held=False):
        try:
            result = simulate(resolved, progress=progress)
        except SimulationInterruptedError as error:
            return _report_interrupted(error, out_dir, args)
        except SimulationDivergedError as error:
            what = (
                "the solver stalled"
                if isinstance(error, SimulationStalledError)
                else ("the closed loop diverged")
            )
            print(
                f"rled-control run: {what} at t = {error.time:.6g} s: {error.reason}",
                file=sys.stderr,
            )
            partial = error.result
            if partial is not None:
                n = partial.q.shape[1]
                state = np.asarray(error.state, dtype=float)
                print(f"  q  = {state[:n].tolist()} rad", file=sys.stderr)
                print(f"  qd = {state[n : 2 * n].tolist()} rad/s", file=sys.stderr)
                print(f"  I  = {state[2 * n : 3 * n].tolist()} A", file=sys.stderr)
                summary, files = write_outputs(
                    partial, out_dir, not args.no_figures, arm=resolved.arm
                )
                print(format_summary(summary))
                print(f"partial record written to {out_dir}/ ({len(files)} files)", file=sys.stderr)
            return 1
        summary, files = write_outputs(result, out_dir, not args.no_figures, arm=resolved.arm)
        print(format_summary(summary))
        names = ", ".join([scenario_path.name] + [path.name for path in files])
        print(f"\nwrote {names} to {out_dir}/", flush=True)
    # a signal held while the record was written has stopped the command here (130 / 143)
    status = 0
    if not summary.get("reached"):
        from rled_control.results.diagnosis import REASONS

        reason = REASONS.get(str(summary.get("reason")), str(summary.get("reason")))
        print(
            f"rled-control run: WARNING: the target was not reached within "
            f"{1e3 * TOLERANCE:g} mm ({reason}): {summary.get('reason_detail')} "
            f"(exit status {NOT_REACHED})",
            file=sys.stderr,
        )
        status = NOT_REACHED
    planned_path = None
    if args.html is not None or args.view:
        from rled_control.viz import planned_path_of

        planned_path = planned_path_of(resolved.controller())  # None: no path to draw
    if args.html is not None:
        from rled_control.viz import to_html

        try:
            to_html(result, args.html, planned_path=planned_path)
        except OSError as error:
            raise OutputPathError(
                args.html, "HTML file (--html)", error.strerror or str(error)
            ) from None
        print(f"wrote {args.html}")
    if args.view:
        from rled_control.viz import play

        play(result, host=args.host, planned_path=planned_path)
    return status
