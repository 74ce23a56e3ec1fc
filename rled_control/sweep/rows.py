"""One run, one row: build the run's scenario, simulate it, and turn its summary into a row.

:func:`execute_run` is the function a Dask worker (or the in-process loop) calls. It never
raises for a run that goes wrong: a diverging loop, an invalid scenario (an unreachable
target is a :class:`~rled_control.errors.ConfigError`), any other error of rled-control, and
even an unexpected exception each become a row whose ``status`` and ``reason`` say what
happened, so that one bad run costs one row, never the sweep.

A run that takes longer than its wall-time limit (:mod:`rled_control.sweep.timelimit`) is
stopped and is an ``error`` row whose reason starts with ``time limit``.

A row holds the run's input columns (:class:`~rled_control.sweep.plan.PlannedRun`), its
``run_id``, ``status`` (:data:`STATUSES`), ``reason``, the outcome columns of
:data:`OUTCOME_COLUMNS` read from :func:`rled_control.commands.run.run_summary`, and the
``task_time`` [s] the worker spent on it (building and resolving included; ``wall_time`` is
the simulation's). A new summary figure is one entry in :data:`OUTCOME_COLUMNS`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

from rled_control.errors import RLEDControlError, SimulationDivergedError

if TYPE_CHECKING:
    from rled_control.sweep.plan import PlannedRun

#: The run finished (whether or not it reached the target).
OK = "ok"
#: The closed loop diverged; the outcome columns are those of the partial record.
DIVERGED = "diverged"
#: The run could not be built or simulated (``reason`` says why).
ERROR = "error"
#: The sweep stopped before the run finished; a resumed sweep runs it.
INTERRUPTED = "interrupted"
#: Every status, in the report's order.
STATUSES = (OK, DIVERGED, ERROR, INTERRUPTED)
#: Columns that measure time, which differ between two executions of the same run.
TIMING_COLUMNS = ("wall_time", "task_time")


def _number(value: Any) -> float | None:
    return None if value is None else float(value)


def _flag(value: Any) -> bool | None:
    return None if value is None else bool(value)


def _largest_excursion(violations: Mapping[str, float] | None) -> float | None:
    if violations is None:
        return None
    return max(violations.values(), default=0.0)


def _joints(violations: Mapping[str, float] | None) -> str | None:
    return None if violations is None else ",".join(sorted(violations))


class OutcomeColumn(NamedTuple):
    """A column read from a run's summary.

    Attributes:
        name: the column's name.
        key: the summary's key.
        convert: the summary value (``None`` when missing) → the cell (``None`` stays).
        kind: the table's type of the column: ``float``, ``bool`` or ``str``.
        description: what the column holds, with its unit.
    """

    name: str
    key: str
    convert: Callable[[Any], Any]
    kind: str
    description: str


#: The outcome columns, in the table's order (a summary without the key gives ``None``).
OUTCOME_COLUMNS: tuple[OutcomeColumn, ...] = (
    OutcomeColumn("final_error_norm", "final_error_norm", _number, "float", "‖e‖ at the end [m]"),
    OutcomeColumn(
        "settling_time", "settling_time", _number, "float", "time to enter and stay in the band [s]"
    ),
    OutcomeColumn(
        "max_error_norm_after_settling",
        "max_error_norm_after_settling",
        _number,
        "float",
        "largest ‖e‖ after settling [m]",
    ),
    OutcomeColumn("peak_current", "peak_current", _number, "float", "max |I| [A]"),
    OutcomeColumn("peak_voltage", "peak_voltage", _number, "float", "max |u| [V]"),
    OutcomeColumn(
        "rms_current_error", "rms_current_error", _number, "float", "RMS of ‖I − I_d‖ [A]"
    ),
    OutcomeColumn(
        "final_current_error", "final_current_error", _number, "float", "‖I − I_d‖ at the end [A]"
    ),
    OutcomeColumn(
        "theta_J_in_bounds", "theta_J_in_bounds", _flag, "bool", "θ̂_J stayed in its bounds"
    ),
    OutcomeColumn("theta_K_positive", "theta_K_positive", _flag, "bool", "θ̂_K stayed positive"),
    OutcomeColumn(
        "joint_limit_violation",
        "joint_limit_violations",
        _largest_excursion,
        "float",
        "largest excursion beyond a joint limit (0: none) [rad or m]",
    ),
    OutcomeColumn(
        "joint_limit_joints",
        "joint_limit_violations",
        _joints,
        "str",
        "joints that left their limits",
    ),
    OutcomeColumn("horizon", "horizon", _number, "float", "requested horizon [s]"),
    OutcomeColumn("simulated_time", "simulated_time", _number, "float", "time simulated [s]"),
    OutcomeColumn("wall_time", "wall_time", _number, "float", "wall time of the simulation [s]"),
)


def outcome(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The outcome columns of a summary, with ``reached``.

    ``reached`` is the summary's own ``reached`` when it has one, otherwise whether the error
    entered the band and stayed there (a settling time exists).
    """
    cells = {column.name: column.convert(summary.get(column.key)) for column in OUTCOME_COLUMNS}
    reached = summary.get("reached")
    cells["reached"] = bool(reached) if reached is not None else cells["settling_time"] is not None
    return cells


def _row(run: PlannedRun, status: str, reason: str | None, summary: Mapping[str, Any]) -> dict:
    row: dict[str, Any] = {"run_id": run.run_id, **dict(run.columns)}
    row["status"] = status
    cells = outcome(summary)
    if status != OK:
        cells["reached"] = False
    row["reached"] = cells.pop("reached")
    row["reason"] = reason if status != OK else summary.get("reason")
    row.update(cells)
    return row


def failure_row(run: PlannedRun, status: str, reason: str) -> dict[str, Any]:
    """The row of a run without a summary (an error, a lost worker, an interruption)."""
    row = _row(run, status, reason, {})
    row["task_time"] = None
    return row


def execute_run(run: PlannedRun) -> dict[str, Any]:
    """Build, resolve and simulate one run; return its row (never raises for the run).

    ``KeyboardInterrupt`` and the other exceptions outside ``Exception`` pass through: an
    interrupted run has no row.
    """
    from rled_control.commands.run import run_summary
    from rled_control.scenario import simulate
    from rled_control.sweep.recipe import scenario_for_run
    from rled_control.sweep.timelimit import RunTimeLimitExceeded, run_time_limit, time_limit

    start = time.perf_counter()
    limit = run.time_limit
    try:
        scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
        limit = run_time_limit(scenario.horizon, run.time_limit)
        with time_limit(limit):
            result = simulate(scenario.resolve(), progress=False)
        row = _row(run, OK, None, run_summary(result, run.tolerance))
    except RunTimeLimitExceeded:
        reason = (
            f"time limit: stopped after {limit:g} s of wall time (the solver crawled); a larger "
            "time_limit lets it finish"
        )
        row = _row(run, ERROR, reason, {})
    except SimulationDivergedError as error:
        partial = {} if error.result is None else run_summary(error.result, run.tolerance)
        reason = f"diverged at t = {error.time:.4g} s: {error.reason}"
        row = _row(run, DIVERGED, reason, partial)
    except RLEDControlError as error:
        row = _row(run, ERROR, f"{type(error).__name__}: {error}", {})
    except Exception as error:  # noqa: BLE001 (one bad run must not end the sweep)
        row = _row(run, ERROR, f"unexpected {type(error).__name__}: {error}", {})
    row["task_time"] = time.perf_counter() - start
    return row
