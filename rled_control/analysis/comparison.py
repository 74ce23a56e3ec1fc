r"""Several controllers on one scenario: the same plant, start, target and estimates, side by side.

:func:`compare` takes an SP-ID scenario (a config, or one built for any arm by
:meth:`Scenario.from_arm <rled_control.scenario.Scenario.from_arm>`) and runs each named
controller on it: the scenario as it is for its own controller, and for each other the
scenario :func:`rled_control.scenario.scenario_for` derives by that controller's documented
rule (same true arm, motors, damping, joint limits, initial state, target, horizon, solver
and initial estimates; its own gains from SP-ID's). Each run gets the figures of merit of
:class:`RunMetrics`, measured on its record:

* reached or not, and why (``result.summary()``'s ``reached``, ``reason``, ``reason_detail``
  from :func:`rled_control.results.diagnosis.diagnose`);
* settling time: the first time after which ‖e‖ stays within 1 mm to the end;
* final error ‖e(T)‖;
* overshoot: how far the tip goes past the target along the initial error direction,
  :math:`\max(0, -\min_t e(t)\cdot e(0)/\|e(0)\|)`;
* peak current max |I|, peak voltage max |u| (the applied voltage);
* electrical energy :math:`\int \sum_j |u_j I_j|\, dt` (each motor's electrical power,
  regeneration not credited), by the trapezoidal rule on the record;
* the fraction of samples with a voltage at its supply limit.

:meth:`Comparison.to_markdown` is the table ``rled-control compare`` writes to
``comparison.md``; a controller whose type declares ``reads_true_model`` (the oracle) is
marked in it. Which controllers run by default is the registry's: every type that declares
``compared`` (:func:`rled_control.config.registry.compared_controllers`), in registration
order.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import InvalidParameterError, SimulationDivergedError
from rled_control.results.summary import summarize

if TYPE_CHECKING:
    from rled_control.results.result import SimulationResult
    from rled_control.scenario import Scenario

__all__ = [
    "Comparison",
    "ComparisonEntry",
    "RunMetrics",
    "compare",
    "overshoot",
]

#: The error band of the settling time [m].
TOLERANCE = 1e-3
#: The table's file name inside the output folder.
COMPARISON_FILE = "comparison.md"
#: What the table says beside a controller that reads the true model.
ORACLE_MARK = "ORACLE: reads the true model"


def __getattr__(name: str) -> Any:
    """``CONTROLLERS``: the controllers :func:`compare` runs by default, read from the registry.

    Kept for the name's first users; it is the registry's
    :func:`~rled_control.config.registry.compared_controllers` at the moment it is read.
    """
    if name == "CONTROLLERS":
        from rled_control.config.registry import compared_controllers

        return compared_controllers()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def overshoot(result: SimulationResult) -> float:
    """How far the tip went past the target along the initial error direction [m] (≥ 0)."""
    if result.t.size == 0:
        return 0.0
    start = result.e[0]
    norm = float(np.linalg.norm(start))
    if norm == 0.0:
        return 0.0
    along = result.e @ (start / norm)
    with np.errstate(invalid="ignore"):
        return float(max(0.0, -np.nanmin(along)))


def electrical_energy(result: SimulationResult) -> float:
    """∫ Σ_j |u_j I_j| dt over the record [J] (trapezoidal rule)."""
    if result.t.size < 2:
        return 0.0
    power = np.sum(np.abs(result.u * result.I), axis=1)
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(result.t)))


@dataclass(frozen=True)
class RunMetrics:
    """The figures of merit of one run (module docstring).

    Attributes:
        reached: within the tolerance to the end.
        reason: a key of :data:`rled_control.results.diagnosis.REASONS`.
        reason_detail: the diagnosis' sentence with its numbers.
        settling_time: time to reach and stay within the tolerance, ``None`` if never. [s]
        final_error: ‖e‖ at the end of the record. [m]
        overshoot: past the target along the initial error direction. [m]
        initial_error: ‖e(0)‖. [m]
        peak_current: max |I|. [A]
        peak_voltage: max |u| (applied). [V]
        electrical_energy: ∫ Σ_j |u_j I_j| dt. [J]
        voltage_saturated_fraction: samples with a voltage at its limit, or ``None`` (no
            limit).
        simulated_time: the record's last time. [s]
        wall_time: the run's wall-clock time. [s]
    """

    reached: bool
    reason: str
    reason_detail: str
    settling_time: float | None
    final_error: float
    overshoot: float
    initial_error: float
    peak_current: float
    peak_voltage: float
    electrical_energy: float
    voltage_saturated_fraction: float | None
    simulated_time: float
    wall_time: float | None

    @classmethod
    def of(cls, result: SimulationResult, tolerance: float = TOLERANCE) -> RunMetrics:
        """The metrics of a (possibly partial) run."""
        summary = summarize(result, tolerance).to_dict()
        return cls(
            reached=bool(summary["reached"]),
            reason=str(summary["reason"]),
            reason_detail=str(summary["reason_detail"]),
            settling_time=summary["settling_time"],
            final_error=float(summary["final_error_norm"] or 0.0),
            overshoot=overshoot(result),
            initial_error=float(result.error_norm[0]) if result.t.size else 0.0,
            peak_current=float(summary["peak_current"] or 0.0),
            peak_voltage=float(summary["peak_voltage"] or 0.0),
            electrical_energy=electrical_energy(result),
            voltage_saturated_fraction=summary["voltage_saturated_fraction"],
            simulated_time=float(summary["simulated_time"] or 0.0),
            wall_time=result.wall_time,
        )


@dataclass(frozen=True, eq=False)
class ComparisonEntry:
    """One controller's run in a comparison.

    Attributes:
        controller: its registered type.
        summary: the type's one-line summary (where its law comes from).
        reads_true_model: whether it is an oracle.
        scenario: the scenario it ran (its own controller section).
        result: its record (partial when it diverged), or ``None`` if nothing was recorded.
        metrics: the figures of merit, or ``None`` without a record.
        stopped: why the run stopped early (divergence or stall), or ``None``.
    """

    controller: str
    summary: str
    reads_true_model: bool
    scenario: Scenario
    result: SimulationResult | None
    metrics: RunMetrics | None
    stopped: str | None = None


@dataclass(frozen=True, eq=False)
class Comparison:
    """Several controllers on one scenario (module docstring).

    Attributes:
        name: the base scenario's name.
        entries: one per controller, in the order asked for.
        tolerance: the settling band. [m]
    """

    name: str | None
    entries: tuple[ComparisonEntry, ...]
    tolerance: float = TOLERANCE

    def entry(self, controller: str) -> ComparisonEntry:
        """The entry of ``controller``.

        Raises:
            KeyError: not in the comparison (the message lists those that are).
        """
        for entry in self.entries:
            if entry.controller == controller:
                return entry
        raise KeyError(
            f"no controller {controller!r} in this comparison; it has "
            f"{[item.controller for item in self.entries]}"
        )

    def to_markdown(self) -> str:
        """The comparison table (and the reasons and rules beneath it) as Markdown."""
        base = self.entries[0].scenario
        lines = [
            f"# Comparison: {self.name or '(unnamed scenario)'}",
            "",
            f"Same plant ({_arm_line(base)}), initial state, target "
            f"{_numbers(base.target)} m, horizon {base.horizon:g} s, solver "
            f"{base.simulation.method} ({base.simulation.mode}), and initial estimates for "
            "every controller; each one's gains by its rule from the SP-ID scenario's "
            "(rled_control/controllers/<controller>/config.py).",
            "",
            "| controller | reached | why | settling to "
            f"{1e3 * self.tolerance:g} mm [s] | final ‖e‖ [mm] | overshoot [mm] | "
            "peak \\|I\\| [A] | peak \\|u\\| [V] | ∫Σ\\|u·I\\| dt [J] | u saturated [%] |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for entry in self.entries:
            name = entry.controller
            if entry.reads_true_model:
                name += f" ({ORACLE_MARK})"
            metrics = entry.metrics
            if metrics is None:
                lines.append(f"| {name} | no | {entry.stopped or 'no record'} |" + " - |" * 7)
                continue
            saturated = (
                "-"
                if metrics.voltage_saturated_fraction is None
                else f"{100 * metrics.voltage_saturated_fraction:.1f}"
            )
            settling = "never" if metrics.settling_time is None else f"{metrics.settling_time:.3g}"
            percent = (
                f" ({100 * metrics.overshoot / metrics.initial_error:.1f} %)"
                if metrics.initial_error > 0
                else ""
            )
            lines.append(
                f"| {name} | {'yes' if metrics.reached else 'no'} | {metrics.reason} | "
                f"{settling} | {1e3 * metrics.final_error:.3g} | "
                f"{1e3 * metrics.overshoot:.3g}{percent} | {metrics.peak_current:.3g} | "
                f"{metrics.peak_voltage:.4g} | {metrics.electrical_energy:.4g} | {saturated} |"
            )
        lines.extend(["", "Why each run ended as it did (`rled_control.results.diagnosis`):", ""])
        for entry in self.entries:
            detail = entry.metrics.reason_detail if entry.metrics is not None else entry.stopped
            lines.append(f"- **{entry.controller}**: {detail}")
        lines.extend(["", "The controllers and their gains:", ""])
        for entry in self.entries:
            lines.append(f"- **{entry.controller}**: {entry.summary}; {_gains_line(entry)}")
        lines.append("")
        return "\n".join(lines)

    def write(self, out_dir: str | os.PathLike[str], figures: bool = True) -> list[Path]:
        """Write ``comparison.md``, the overlay figures and each run's scenario and record.

        Each controller gets ``<out_dir>/<controller>/`` with its ``scenario.yaml``
        (``rled-control run`` on it repeats the run) and ``result.npz``.

        Returns:
            The files written.
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        for entry in self.entries:
            run_dir = folder / entry.controller
            run_dir.mkdir(parents=True, exist_ok=True)
            scenario_file = run_dir / "scenario.yaml"
            scenario_file.write_text(entry.scenario.to_yaml())
            written.append(scenario_file)
            if entry.result is not None:
                written.append(entry.result.save(run_dir / "result.npz"))
        if figures:
            from rled_control.analysis.comparison_figures import save_comparison_figures

            written.extend(save_comparison_figures(self, folder))
        table = folder / COMPARISON_FILE
        table.write_text(self.to_markdown())
        written.append(table)
        return written


def _numbers(values: Any) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in np.asarray(values).reshape(-1)) + "]"


def _gains_line(entry: ComparisonEntry) -> str:
    """The entry's gains (and current-loop bandwidth), as its section gives them."""
    section = entry.scenario.controller
    parts = []
    gains = getattr(section, "gains", None)
    if gains is not None:
        for key, value in gains.model_dump().items():
            if key == "allow_zero_integral" or value is None:
                continue
            parts.append(f"{key} = {_compact(value)}")
    loop = getattr(section, "current_loop", None)
    if loop is not None:
        parts.append(f"current-loop bandwidth ω_c = {_compact(loop.bandwidth)} 1/s")
    return ", ".join(parts) + "."


def _compact(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(f"{float(v):.4g}" for v in value) + "]"
    return f"{float(value):.4g}"


def _arm_line(scenario: Scenario) -> str:
    robot = scenario.robot
    source = robot.example_robot_data or (robot.urdf.name if robot.urdf is not None else "?")
    return f"{source}, tip {robot.tip}, task axes {robot.task_axes}"


def compare(
    scenario: Scenario | str | os.PathLike[str],
    controllers: tuple[str, ...] | list[str] | None = None,
    *,
    tolerance: float = TOLERANCE,
    progress: bool | None = False,
) -> Comparison:
    """Run each controller on the same scenario and measure it (module docstring).

    Args:
        scenario: a scenario (or a config file) whose controller is SP-ID, or already one of
            ``controllers`` (the others are derived from SP-ID, so they need an SP-ID base).
        controllers: registered controller types, in the table's order (``None``: every
            type that declares ``compared``, in registration order).
        tolerance: the settling band [m].
        progress: show progress bars (``None``: the simulator's default).

    Returns:
        The :class:`Comparison`; a run that diverged or stalled keeps its partial record.

    Raises:
        ConfigError: the scenario fails a check, or a baseline cannot be derived from it.
        UnknownControllerError: an unregistered controller name.
        InvalidParameterError: no controller, or one named twice.
    """
    from rled_control.config.registry import compared_controllers
    from rled_control.scenario import (
        ResolvedScenario,
        controller_type,
        load_scenario,
        scenario_for,
        simulate,
    )

    base = scenario if not isinstance(scenario, str | os.PathLike) else load_scenario(scenario)
    names = list(compared_controllers() if controllers is None else controllers)
    if not names or len(set(names)) != len(names):
        raise InvalidParameterError("controllers", names, "name at least one controller, each once")
    types = [controller_type(name) for name in names]  # unknown names fail before any run
    # resolved once: each baseline's rule reads the SP-ID scenario's arm and settings
    source: Scenario | ResolvedScenario = (
        base.resolve() if any(name != base.controller.type for name in names) else base
    )
    own_scenarios = [scenario_for(source, name) for name in names]  # every rule before any run
    entries = []
    for name, entry, own in zip(names, types, own_scenarios, strict=True):
        stopped = None
        try:
            result: SimulationResult | None = simulate(own, progress=progress)
        except SimulationDivergedError as error:
            result = error.result
            stopped = f"{error.reason} at t = {error.time:.4g} s"
        metrics = None if result is None or result.t.size == 0 else RunMetrics.of(result, tolerance)
        entries.append(
            ComparisonEntry(
                controller=name,
                summary=entry.summary,
                reads_true_model=entry.reads_true_model,
                scenario=own,
                result=result,
                metrics=metrics,
                stopped=stopped,
            )
        )
    return Comparison(name=base.name, entries=tuple(entries), tolerance=tolerance)
