r"""Figures of a closed-loop run, after the paper's Figs. 3-6, plus the adaptive estimates.

* :func:`plot_position_errors` — task-space position errors :math:`e = X - X_d` over time
  (paper Figs. 3 and 5), with :math:`\|e\|` on a log scale below.
* :func:`plot_currents` — current tracking errors :math:`\tilde I = I - I_d` (Figs. 4 and 6,
  top) and real vs desired currents (Figs. 4 and 6, bottom).
* :func:`plot_kinematic_estimates` — the estimates with one entry per kinematic parameter
  (SP-ID's :math:`\hat\theta_J(t)`), with their projection bounds and the true values.
* :func:`plot_actuator_estimates` — the estimates with one entry per joint (SP-ID's
  :math:`\hat\theta_K, \hat K'_N, \hat L, \hat R, \hat K_E`), with their bounds and the
  true motor constants.
* :func:`plot_voltages` — the armature voltages u(t).
* :func:`plot_believed_tip_error` — the believed tip's error
  :math:`\|\varepsilon\| = \|h(q, \hat\theta_J) - X\|` beside :math:`\|e\|`, on the same log
  scale: what the composite kinematic term (DESIGN.md section 5) drives to zero.

The estimate figures draw whatever the run's controller describes
(``result.record.controller.estimates``: names, symbols, units, bounds, the true quantity);
the true values and bounds come from the result's :class:`~rled_control.results.record.RunRecord`.
Every function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (no
global figure registry, no GUI backend needed); :func:`save_figures` writes them as PNG, each
figure whose data the run has (:func:`available_figures`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.controllers.base import EstimateInfo
    from rled_control.results.result import SimulationResult

__all__ = [
    "FIGURES",
    "available_figures",
    "plot_actuator_estimates",
    "plot_believed_tip_error",
    "plot_currents",
    "plot_kinematic_estimates",
    "plot_position_errors",
    "plot_voltages",
    "save_figures",
]

#: Band drawn on the error-norm plot [m].
ERROR_BAND = 1e-3
_TIME_LABEL = "time $t$ [s]"
_TRUE_STYLE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.0, "alpha": 0.8}
_BOUND_STYLE: dict[str, Any] = {"linestyle": ":", "linewidth": 1.0, "color": "0.4"}


def _title(result: SimulationResult, what: str) -> str:
    name = result.record.name
    title = f"{what} — {name}" if name else what
    if result.truncated:
        how = result.divergence.kind if result.divergence is not None else "diverged"
        title += f" ({how} at t = {result.t[-1]:.4g} s)" if result.t.size else f" ({how})"
    return title


def _figure(rows: int, columns: int = 1, *, height: float = 2.6) -> tuple[Figure, np.ndarray]:
    figure = Figure(
        figsize=(7.5 if columns == 1 else 10.0, 0.6 + height * rows), layout="constrained"
    )
    axes = figure.subplots(rows, columns, squeeze=False, sharex=True)
    return figure, axes


def _finish(axes: Axes, ylabel: str, *, legend: bool = True) -> None:
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    if legend and axes.get_legend_handles_labels()[0]:
        axes.legend(loc="best", fontsize="small")


def plot_position_errors(result: SimulationResult) -> Figure:
    r"""Task-space position errors :math:`e_i(t) = X_i(t) - X_{d,i}` (paper Figs. 3, 5).

    Top: each component of e [m]; bottom: :math:`\|e(t)\|` [m] on a log scale, with the
    1 mm band.
    """
    figure, axes = _figure(2)
    top, bottom = axes[:, 0]
    for i, axis in enumerate(result.task_axes):
        top.plot(result.t, result.e[:, i], label=f"$e_{axis}$")
    top.axhline(0.0, color="0.5", linewidth=0.6)
    _finish(top, "position error $e$ [m]")
    top.set_title(_title(result, "Task-space position errors"))
    norm = np.maximum(result.error_norm, np.finfo(float).tiny)
    bottom.semilogy(result.t, norm, color="k", label=r"$\|e\|$")
    bottom.axhline(ERROR_BAND, color="tab:red", linestyle="--", linewidth=0.8, label="1 mm")
    _finish(bottom, r"$\|e\|$ [m]")
    bottom.set_xlabel(_TIME_LABEL)
    return figure


def _zoom_inset(axes: Axes, t: np.ndarray, values: np.ndarray) -> None:
    """An inset with the last 90 % of the run, where the start-up transient hides the rest."""
    if t.size < 20 or not t[-1] > t[0]:
        return
    keep = t >= t[0] + 0.1 * (t[-1] - t[0])
    inset = axes.inset_axes((0.4, 0.1, 0.55, 0.45))
    for k in range(values.shape[1]):
        inset.plot(t[keep], values[keep, k], linewidth=1.0)
    inset.axhline(0.0, color="0.5", linewidth=0.6)
    inset.tick_params(labelsize="x-small")
    inset.set_title(f"zoom, t ≥ {t[keep][0]:.3g} s [A]", fontsize="x-small")
    inset.grid(True, alpha=0.3)


def plot_currents(result: SimulationResult) -> Figure:
    r"""Current tracking (paper Figs. 4, 6).

    Top: tracking errors :math:`\tilde I_k = I_k - I_{d,k}` [A]; bottom: real currents
    :math:`I_k` (solid) and desired currents :math:`I_{d,k}` (dashed) [A].
    """
    figure, axes = _figure(2)
    top, bottom = axes[:, 0]
    error = result.current_error
    for k, joint in enumerate(result.joint_names):
        top.plot(result.t, error[:, k], label=rf"$\tilde I_{k + 1}$ ({joint})")
    top.axhline(0.0, color="0.5", linewidth=0.6)
    _finish(top, r"$\tilde I = I - I_d$ [A]")
    top.set_title(_title(result, "Current tracking: errors and real vs desired"))
    _zoom_inset(top, result.t, error)
    for k, joint in enumerate(result.joint_names):
        (line,) = bottom.plot(result.t, result.I[:, k], label=f"$I_{k + 1}$ ({joint})")
        bottom.plot(
            result.t,
            result.I_d[:, k],
            color=line.get_color(),
            linestyle="--",
            label=f"$I_{{d,{k + 1}}}$",
        )
    _finish(bottom, "current [A]")
    bottom.set_xlabel(_TIME_LABEL)
    return figure


def _estimates(result: SimulationResult, entries: str) -> list[EstimateInfo]:
    return [info for info in result.estimate_info if info.entries == entries]


def _label(info: EstimateInfo, entry: str = "") -> str:
    """``$symbol$ [entry] (eq. N) [unit]``."""
    name = f" {entry}" if entry else ""
    equation = f" (eq. {info.equation})" if info.equation else ""
    return rf"${info.symbol}${name}{equation} [{info.unit}]"


def _bound_lines(panel: Axes, info: EstimateInfo, index: int) -> None:
    """Dotted lines at the finite bounds of entry ``index`` of an estimate."""
    label: str | None = "bounds"
    for bounds in (info.lower, info.upper):
        if bounds is not None and np.isfinite(bounds[index]):
            panel.axhline(float(bounds[index]), label=label, **_BOUND_STYLE)
            label = None


def plot_kinematic_estimates(result: SimulationResult) -> Figure:
    r"""The estimates with one entry per kinematic parameter, one panel per parameter.

    For SP-ID, :math:`\hat\theta_J(t)` (eq. 12). Dotted: the projection bounds (eq. 14);
    dashed: the true value, when the record knows it (runs from a scenario).

    Raises:
        InvalidParameterError: the run's controller has no such estimate.
    """
    infos = _estimates(result, "kinematic_parameter")
    if not infos:
        raise InvalidParameterError(
            "result", result.record.controller.type, "the controller has no kinematic estimate"
        )
    names = result.parameter_names
    panels = [(info, j) for info in infos for j in range(info.size)]
    figure, axes = _figure(len(panels), height=1.9)
    truths = {info.name: result.record.true_values(info) for info in infos}
    for row, (info, j) in enumerate(panels):
        panel = axes[row, 0]
        panel.plot(result.t, result.estimates[info.name][:, j], color="tab:blue", label="estimate")
        truth = truths[info.name]
        if truth is not None:
            panel.axhline(truth[j], color="tab:green", label="true", **_TRUE_STYLE)
        _bound_lines(panel, info, j)
        entry = names[j] if j < len(names) else f"[{j}]"
        _finish(panel, _label(info, entry), legend=row == 0)
    symbols = ", ".join(rf"${info.symbol}$" for info in infos)
    axes[0, 0].set_title(_title(result, f"Kinematic estimates {symbols}"))
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    return figure


def plot_actuator_estimates(result: SimulationResult) -> Figure:
    r"""The estimates with one entry per joint, one panel each, one line per joint.

    For SP-ID: :math:`\hat\theta_K` (diagonal of :math:`\hat K_N` in :math:`I_d`),
    :math:`\hat K'_N`, :math:`\hat L`, :math:`\hat R`, :math:`\hat K_E`; dashed: the true
    motor constants (from the record). Bounds are not drawn here: θ̂_K's floor (15), a
    thousandth of the estimate, would squash its panel. The paper's laws do not make these
    estimates converge to the truth; they only keep the Lyapunov function (43) decreasing.

    Raises:
        InvalidParameterError: the run's controller has no per-joint estimate.
    """
    infos = _estimates(result, "joint")
    if not infos:
        raise InvalidParameterError(
            "result", result.record.controller.type, "the controller has no per-joint estimate"
        )
    figure, axes = _figure((len(infos) + 1) // 2, 2, height=2.3)
    panels = axes.reshape(-1)
    for index, (panel, info) in enumerate(zip(panels, infos, strict=False)):
        values = result.estimates[info.name]
        truth = result.record.true_values(info)
        for k, joint in enumerate(result.joint_names):
            (line,) = panel.plot(result.t, values[:, k], label=f"joint {k + 1} ({joint})")
            if truth is not None:
                panel.axhline(truth[k], color=line.get_color(), **_TRUE_STYLE)
        _finish(panel, _label(info), legend=index == 0)
        panel.tick_params(labelbottom=True)
        panel.set_xlabel(_TIME_LABEL)
    for panel in panels[len(infos) :]:
        panel.set_visible(False)
    figure.suptitle(_title(result, "Per-joint estimates (dashed: true values)"))
    return figure


def plot_voltages(result: SimulationResult) -> Figure:
    """The armature voltages u(t) applied to the motors (eq. 36) [V]."""
    figure, axes = _figure(1)
    panel = axes[0, 0]
    for k, joint in enumerate(result.joint_names):
        panel.plot(result.t, result.u[:, k], label=f"$u_{k + 1}$ ({joint})")
    _finish(panel, "voltage $u$ [V]")
    panel.set_title(_title(result, "Armature voltages"))
    panel.set_xlabel(_TIME_LABEL)
    return figure


def plot_believed_tip_error(result: SimulationResult) -> Figure:
    r"""The believed tip's error :math:`\|h(q, \hat\theta_J) - X\|` beside :math:`\|e\|`.

    Left: :math:`\|e(t)\| = \|X - X_d\|`, the regulation; right: :math:`\|\varepsilon(t)\|`,
    how far the tip the controller believes in (the playback's magenta marker) is from the
    true tip (blue). Both [m] on one log scale, with the 1 mm band. With the paper's law (12)
    ‖ε‖ freezes when the arm stops; with the composite term (Γ > 0) it decays to zero.

    Raises:
        InvalidParameterError: the run's controller has no kinematic estimate.
        UrdfNotFoundError: the recorded URDF is gone (h needs the chain).
    """
    from rled_control.results.believed import believed_tip_error

    epsilon = believed_tip_error(result)
    if epsilon is None:
        raise InvalidParameterError(
            "result", result.record.controller.type, "the controller has no kinematic estimate"
        )
    figure = Figure(figsize=(10.0, 3.6), layout="constrained")
    left, right = figure.subplots(1, 2, sharey=True)
    tiny = np.finfo(float).tiny
    left.semilogy(result.t, np.maximum(result.error_norm, tiny), color="k", label=r"$\|e\|$")
    right.semilogy(
        result.t,
        np.maximum(np.linalg.norm(epsilon, axis=1), tiny),
        color="tab:purple",
        label=r"$\|h(q, \hat\theta_J) - X\|$",
    )
    gains = result.record.controller.settings.get("gains", {})
    gamma = gains.get("Gamma") if isinstance(gains, dict) else None
    for panel, label in (
        (left, r"regulation $\|e\| = \|X - X_d\|$ [m]"),
        (right, r"believed tip $\|\varepsilon\|$ [m]"),
    ):
        panel.axhline(ERROR_BAND, color="tab:red", linestyle="--", linewidth=0.8, label="1 mm")
        _finish(panel, label)
        panel.set_xlabel(_TIME_LABEL)
    right.tick_params(labelleft=True)
    what = "Regulation and believed tip"
    if gamma is not None:
        what += rf" ($\Gamma$ = {gamma})"
    figure.suptitle(_title(result, what))
    return figure


#: File stem → figure function, in the order :func:`save_figures` writes them.
FIGURES: dict[str, Callable[[SimulationResult], Figure]] = {
    "position_errors": plot_position_errors,
    "currents": plot_currents,
    "kinematic_estimates": plot_kinematic_estimates,
    "actuator_estimates": plot_actuator_estimates,
    "voltages": plot_voltages,
    "believed_tip_error": plot_believed_tip_error,
}


def available_figures(result: SimulationResult) -> list[str]:
    """The names of :data:`FIGURES` that have data in ``result``, in :data:`FIGURES` order.

    An estimate figure needs the run's controller to have estimates of its kind.
    """
    entries = {info.entries for info in result.estimate_info}
    needs = {
        "kinematic_estimates": "kinematic_parameter",
        "actuator_estimates": "joint",
        "believed_tip_error": "kinematic_parameter",
    }
    return [name for name in FIGURES if name not in needs or needs[name] in entries]


def save_figures(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    dpi: int = 120,
    names: Sequence[str] | None = None,
) -> list[Path]:
    """Write the figures of :data:`FIGURES` as ``<out_dir>/<name>.png``.

    Args:
        result: the run to plot.
        out_dir: folder to write into (created if needed).
        dpi: resolution of the PNG files.
        names: a subset of :data:`FIGURES` to write (default: :func:`available_figures`).

    Returns:
        The files written, in :data:`FIGURES` order. Each is written to a temporary file and
        renamed onto its name (:func:`rled_control.support.atomic_files.write_atomically`).

    Raises:
        KeyError: an unknown figure name (the message lists the valid ones).
        OSError: a file cannot be written (the previous file of that name is left as it was).
    """
    from rled_control.support.atomic_files import write_atomically

    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    selected = available_figures(result) if names is None else list(names)
    unknown = [name for name in selected if name not in FIGURES]
    if unknown:
        raise KeyError(f"unknown figure(s) {unknown}; available: {list(FIGURES)}")
    written = []
    for name in selected:
        figure = FIGURES[name](result)
        path = folder / f"{name}.png"
        # whole or not at all: a full disk leaves the previous figure, never a cut-short PNG
        write_atomically(path, partial(figure.savefig, dpi=dpi, format="png"))
        written.append(path)
    return written
