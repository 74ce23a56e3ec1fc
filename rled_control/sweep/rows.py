"""One run, one row: build the run's scenario, simulate it, and turn its summary into a row.

:func:`execute_run` is the function a Dask worker (or the in-process loop) calls. It never
raises for a run that goes wrong: a diverging loop, a stalled solver, an invalid scenario
(an unreachable target is a :class:`~rled_control.errors.ConfigError`), any other error of
rled-control, and even an unexpected exception each become a row whose ``status``,
``reason`` and ``reason_detail`` say what happened, so that one bad run costs one row, never
the sweep.

A run cannot crawl for ever: the scenario's stall budgets stop it
(``simulation.max_evaluations_per_second``, deterministic and on by default, and
``simulation.max_wall_time`` when set, e.g. by ``rled-control sweep --time-limit``;
:class:`~rled_control.integration.settings.SimulationSettings`), and it is a ``stalled`` row with
the record up to then.

A row holds the run's input columns (:class:`~rled_control.sweep.plan.PlannedRun`), its
``run_id``, ``status`` (:data:`STATUSES`), ``reached``, ``reason`` and ``reason_detail``,
the outcome columns of :data:`OUTCOME_COLUMNS` read from
:func:`rled_control.results.summary.summarize` (the summary ``rled-control run`` writes, with
the self-collision check unless the spec turns it off), and the ``task_time`` [s] the worker
spent on it (building and resolving included; ``wall_time`` is the simulation's). A new
summary figure is one entry in :data:`OUTCOME_COLUMNS`.

``reason`` is a short key to group by: for a run with a record (``ok``, ``diverged``,
``stalled``) the verdict of :func:`rled_control.results.diagnosis.diagnose` (a key of
:data:`rled_control.results.diagnosis.REASONS`: ``reached``, ``still_converging``, ``joint_limit``,
``diverged``, ...); for an ``error`` row the error's type (``ConfigError``, ...); for an
``interrupted`` row ``interrupted``. ``reason_detail`` is the sentence with the numbers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

from rled_control.errors import RLEDControlError, SimulationDivergedError, SimulationStalledError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.sweep.plan import PlannedRun

#: The run finished (whether or not it reached the target: see ``reached``).
OK = "ok"
#: The closed loop diverged; the outcome columns are those of the partial record.
DIVERGED = "diverged"
#: The solver ran past a stall budget; the outcome columns are those of the partial record.
STALLED = "stalled"
#: The run could not be built or simulated (``reason`` and ``reason_detail`` say why).
ERROR = "error"
#: The sweep stopped before the run finished; a resumed sweep runs it.
INTERRUPTED = "interrupted"
#: Every status, in the report's order.
STATUSES = (OK, DIVERGED, STALLED, ERROR, INTERRUPTED)
#: The statuses of a run that failed (the report lists their reasons).
FAILED = (DIVERGED, STALLED, ERROR)
#: Columns that measure time, which differ between two executions of the same run.
TIMING_COLUMNS = ("wall_time", "task_time")


def _number(value: Any) -> float | None:
    return None if value is None else float(value)


def _flag(value: Any) -> bool | None:
    return None if value is None else bool(value)


def _text(value: Any) -> str | None:
    return None if value is None else str(value)


def _largest(values: Mapping[str, float] | None) -> float | None:
    if values is None:
        return None
    return max(values.values(), default=0.0)


def _joints(values: Mapping[str, Any] | list[str] | None) -> str | None:
    return None if values is None else ",".join(sorted(values))


def _collided(value: Any) -> bool | None:
    """Whether two links collided: a ``{time, pair}`` is True, ``None`` False (checked, free).

    A string (``unavailable: ...``: no collision geometry) is ``None``: not checked (as is a
    summary without the key, :func:`outcome`).
    """
    if isinstance(value, Mapping):
        return True
    return False if value is None else None


def _collision_time(value: Any) -> float | None:
    return float(value["time"]) if isinstance(value, Mapping) else None


def _collision_pair(value: Any) -> str | None:
    return ",".join(value["pair"]) if isinstance(value, Mapping) else None


def _engine_figure(name: str) -> Callable[[Any], Any]:
    """The figure ``name`` of a plant engine's report (``summary["engine"]``), if any."""

    def convert(engine: Any) -> float | None:
        if not isinstance(engine, Mapping):
            return None
        if name == "first_contact_time":
            first = engine.get("first_contact")
            return float(first["time"]) if isinstance(first, Mapping) else None
        if name == "peak_temperature_rise":
            rise = engine.get(name)
            return None if rise is None else float(max(rise, default=0.0))
        return _number(engine.get(name))

    return convert


class OutcomeColumn(NamedTuple):
    """A column read from a run's summary.

    Attributes:
        name: the column's name.
        key: the summary's key.
        convert: the summary's value → the cell (not called when the summary lacks the key:
            the cell is then ``None``).
        kind: the table's type of the column: ``float``, ``bool`` or ``str``.
        description: what the column holds, with its unit.
    """

    name: str
    key: str
    convert: Callable[[Any], Any]
    kind: str
    description: str


#: The outcome columns, in the table's order.
OUTCOME_COLUMNS: tuple[OutcomeColumn, ...] = (
    OutcomeColumn(
        "controller_type",
        "controller",
        _text,
        "str",
        "the controller's registered type (the input column ``controller`` is a section)",
    ),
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
    OutcomeColumn(
        "observed_rate", "observed_rate", _number, "float", "decay rate of ‖e‖ at the end [1/s]"
    ),
    OutcomeColumn(
        "remaining_time",
        "remaining_time",
        _number,
        "float",
        "still converging: the time it would still need [s]",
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
        "voltage_saturated_fraction",
        "voltage_saturated_fraction",
        _number,
        "float",
        "fraction of samples with a voltage at its supply (none without a supply)",
    ),
    OutcomeColumn(
        "rated_current_ratio",
        "rated_current_exceeded",
        _largest,
        "float",
        "largest |I| / rated current where above 1 (0: within the rating)",
    ),
    OutcomeColumn(
        "rated_current_joints",
        "rated_current_exceeded",
        _joints,
        "str",
        "joints whose current exceeded the rating",
    ),
    OutcomeColumn(
        "theta_J_in_bounds", "theta_J_in_bounds", _flag, "bool", "θ̂_J stayed in its bounds"
    ),
    OutcomeColumn("theta_K_positive", "theta_K_positive", _flag, "bool", "θ̂_K stayed positive"),
    OutcomeColumn(
        "joint_limit_violation",
        "joint_limit_violations",
        _largest,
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
    OutcomeColumn(
        "stop_contact", "stop_contact", _joints, "str", "joints that touched a hard stop"
    ),
    OutcomeColumn(
        "velocity_limit_ratio",
        "velocity_limit_exceeded",
        _largest,
        "float",
        "largest |q̇| / URDF velocity limit where above 1 (0: within the limits)",
    ),
    OutcomeColumn(
        "velocity_limit_joints",
        "velocity_limit_exceeded",
        _joints,
        "str",
        "joints faster than their URDF velocity limit",
    ),
    OutcomeColumn(
        "self_collision",
        "self_collision",
        _collided,
        "bool",
        "two non-adjacent links collided (none: not checked, e.g. no collision geometry)",
    ),
    OutcomeColumn(
        "self_collision_time", "self_collision", _collision_time, "float", "first collision [s]"
    ),
    OutcomeColumn("self_collision_pair", "self_collision", _collision_pair, "str", "the two links"),
    OutcomeColumn(
        "first_contact_time",
        "engine",
        _engine_figure("first_contact_time"),
        "float",
        "MuJoCo: first self-contact (none: no contact, or the Pinocchio plant) [s]",
    ),
    OutcomeColumn(
        "peak_contact_force",
        "engine",
        _engine_figure("peak_contact_force"),
        "float",
        "MuJoCo: largest total normal contact force [N]",
    ),
    OutcomeColumn(
        "max_penetration",
        "engine",
        _engine_figure("max_penetration"),
        "float",
        "MuJoCo: deepest penetration of two links (the report's tolerance: 3 mm) [m]",
    ),
    OutcomeColumn(
        "peak_temperature_rise",
        "engine",
        _engine_figure("peak_temperature_rise"),
        "float",
        "MuJoCo thermal effect: largest winding temperature rise [K]",
    ),
    OutcomeColumn("horizon", "horizon", _number, "float", "requested horizon [s]"),
    OutcomeColumn("simulated_time", "simulated_time", _number, "float", "time simulated [s]"),
    OutcomeColumn("wall_time", "wall_time", _number, "float", "wall time of the simulation [s]"),
    OutcomeColumn(
        "backend",
        "backend",
        _text,
        "str",
        "the code that computed the run: compiled (the kernel) or python (the summary's "
        "backend_reason says why)",
    ),
)


def outcome(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The outcome columns of a summary (``None`` for each key it lacks)."""
    return {
        column.name: column.convert(summary[column.key]) if column.key in summary else None
        for column in OUTCOME_COLUMNS
    }


def _row(
    run: PlannedRun, status: str, reason: str, detail: str, summary: Mapping[str, Any]
) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        **dict(run.columns),
        "status": status,
        "reached": status == OK and summary.get("reached") is True,
        "reason": reason,
        "reason_detail": detail,
        **outcome(summary),
    }


def failure_row(run: PlannedRun, status: str, reason: str, detail: str) -> dict[str, Any]:
    """The row of a run without a summary (an error, a lost worker, an interruption)."""
    row = _row(run, status, reason, detail, {})
    row["task_time"] = None
    return row


def _recorded_row(
    run: PlannedRun, status: str, summary: Mapping[str, Any], fallback: str
) -> dict[str, Any]:
    """The row of a run with a record: the summary's verdict, or ``fallback`` without one."""
    reason = summary.get("reason")
    if reason is None:
        return _row(run, status, status, fallback, summary)
    return _row(run, status, str(reason), str(summary.get("reason_detail")), summary)


def execute_run(run: PlannedRun) -> dict[str, Any]:
    """Build, resolve and simulate one run; return its row (never raises for the run).

    ``KeyboardInterrupt`` (including
    :class:`~rled_control.errors.SimulationInterruptedError`, which is also an
    :class:`~rled_control.errors.RLEDControlError`) and the other exceptions outside
    ``Exception`` pass through: an interrupted run has no row.
    """
    from rled_control.config.plugins import load_plugins
    from rled_control.results.summary import summarize
    from rled_control.scenario import simulate
    from rled_control.sweep.recipe import scenario_for_run

    start = time.perf_counter()
    arm: ArmModel | None = None
    try:
        load_plugins(run.plugins)  # once per process: the worker's registry has them too
        resolved = scenario_for_run(run.recipe, run.inputs, run.overrides).resolve()
        arm = resolved.arm  # the summary's arm: the recorded URDF is not loaded again
        result = simulate(resolved, progress=False)
        summary = summarize(result, run.tolerance, collisions=run.collisions, arm=arm).to_dict()
        row = _recorded_row(run, OK, summary, "")
    except SimulationDivergedError as error:
        status = STALLED if isinstance(error, SimulationStalledError) else DIVERGED
        partial = (
            {}
            if error.result is None
            else summarize(
                error.result, run.tolerance, collisions=run.collisions, arm=arm
            ).to_dict()
        )
        row = _recorded_row(run, status, partial, f"at t = {error.time:.4g} s: {error.reason}")
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM (SimulationInterruptedError is also an RLEDControlError): the sweep
        # stops and the run has no row, so a resumed sweep runs it again
        raise
    except RLEDControlError as error:
        row = _row(run, ERROR, type(error).__name__, str(error), {})
    except Exception as error:  # noqa: BLE001 (one bad run must not end the sweep)
        name = type(error).__name__
        row = _row(run, ERROR, name, f"unexpected {name}: {error}", {})
    row["task_time"] = time.perf_counter() - start
    return row
