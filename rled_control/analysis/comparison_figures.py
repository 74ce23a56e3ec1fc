r"""Overlay figures of a comparison: every controller's run on the same axes.

* :func:`plot_error_norms` — :math:`\|e(t)\|` on a log scale, with the 1 mm band;
* :func:`plot_current_errors` — :math:`I - I_d` per joint;
* :func:`plot_voltages` — the applied voltage u per joint.

One colour per controller, the same in every figure; the oracle's legend entry says that it
reads the true model. Figures are built without ``pyplot`` (as in
:mod:`rled_control.results.figures`);
:func:`save_comparison_figures` writes them as PNG.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from rled_control.analysis.comparison import Comparison, ComparisonEntry
    from rled_control.results.result import SimulationResult

__all__ = [
    "COMPARISON_FIGURES",
    "plot_current_errors",
    "plot_error_norms",
    "plot_voltages",
    "save_comparison_figures",
]

_TIME_LABEL = "time $t$ [s]"
#: One colour per position in the comparison.
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _runs(comparison: Comparison) -> list[tuple[ComparisonEntry, SimulationResult, str, str]]:
    """(entry, result, label, colour) for every entry with a record."""
    runs = []
    for index, entry in enumerate(comparison.entries):
        if entry.result is None or entry.result.t.size == 0:
            continue
        label = entry.controller + (" (oracle, true model)" if entry.reads_true_model else "")
        if entry.stopped:
            label += " (stopped early)"
        runs.append((entry, entry.result, label, _COLOURS[index % len(_COLOURS)]))
    return runs


def _title(comparison: Comparison, what: str) -> str:
    return f"{what} — {comparison.name}" if comparison.name else what


def _finish(axes: Axes, ylabel: str, legend: bool) -> None:
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    if legend and axes.get_legend_handles_labels()[0]:
        axes.legend(loc="best", fontsize="small")


def plot_error_norms(comparison: Comparison) -> Figure:
    r""":math:`\|e(t)\|` [m] of every controller on one log-scale panel, with the 1 mm band."""
    figure = Figure(figsize=(7.5, 3.8), layout="constrained")
    axes = figure.subplots()
    for _, result, label, colour in _runs(comparison):
        norm = np.maximum(result.error_norm, np.finfo(float).tiny)
        axes.semilogy(result.t, norm, color=colour, label=label)
    axes.axhline(
        comparison.tolerance, color="0.3", linestyle="--", linewidth=0.8, label="1 mm band"
    )
    _finish(axes, r"$\|e\| = \|X - X_d\|$ [m]", legend=True)
    axes.set_xlabel(_TIME_LABEL)
    axes.set_title(_title(comparison, "Task-space error"))
    return figure


def _per_joint(
    comparison: Comparison,
    values: Callable[[SimulationResult], np.ndarray],
    ylabel: str,
    title: str,
) -> Figure:
    runs = _runs(comparison)
    n = runs[0][1].q.shape[1] if runs else 1
    figure = Figure(figsize=(7.5, 0.8 + 1.9 * n), layout="constrained")
    axes = figure.subplots(n, 1, squeeze=False, sharex=True)[:, 0]
    names = runs[0][1].joint_names if runs else ()
    for joint, panel in enumerate(axes):
        for _, result, label, colour in runs:
            panel.plot(result.t, values(result)[:, joint], color=colour, linewidth=1.0, label=label)
        panel.axhline(0.0, color="0.5", linewidth=0.6)
        joint_name = f" ({names[joint]})" if joint < len(names) else ""
        _finish(panel, f"joint {joint + 1}{joint_name}\n{ylabel}", legend=joint == 0)
    axes[0].set_title(_title(comparison, title))
    axes[-1].set_xlabel(_TIME_LABEL)
    return figure


def plot_current_errors(comparison: Comparison) -> Figure:
    r"""The current tracking error :math:`I - I_d` [A], one panel per joint."""
    return _per_joint(
        comparison, lambda result: result.current_error, r"$I - I_d$ [A]", "Current tracking error"
    )


def plot_voltages(comparison: Comparison) -> Figure:
    """The applied armature voltage u [V], one panel per joint."""
    return _per_joint(comparison, lambda result: result.u, "$u$ [V]", "Armature voltage")


#: File stem → figure function, in the order :func:`save_comparison_figures` writes them.
COMPARISON_FIGURES: dict[str, Callable[[Comparison], Figure]] = {
    "error_norm": plot_error_norms,
    "current_error": plot_current_errors,
    "voltage": plot_voltages,
}


def save_comparison_figures(
    comparison: Comparison, out_dir: str | Path, *, dpi: int = 110
) -> list[Path]:
    """Write :data:`COMPARISON_FIGURES` as ``<out_dir>/<name>.png``; return the files."""
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, function in COMPARISON_FIGURES.items():
        path = folder / f"{name}.png"
        function(comparison).savefig(path, dpi=dpi)
        written.append(path)
    return written
