r"""Figures of a closed-loop run, after the paper's Figs. 3-6, plus the adaptive estimates.

* :func:`plot_position_errors` — task-space position errors :math:`e = X - X_d` over time
  (paper Figs. 3 and 5), with :math:`\|e\|` on a log scale below.
* :func:`plot_currents` — current tracking errors :math:`\tilde I = I - I_d` (Figs. 4 and 6,
  top) and real vs desired currents (Figs. 4 and 6, bottom).
* :func:`plot_kinematic_estimates` — :math:`\hat\theta_J(t)` with its projection bounds and
  the true values when the result's metadata holds them.
* :func:`plot_actuator_estimates` — :math:`\hat\theta_K, \hat L, \hat R, \hat K_E,
  \hat K'_N` over time, with the true motor constants when known.
* :func:`plot_voltages` — the armature voltages u(t).

Every function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (no
global figure registry, no GUI backend needed); :func:`save_figures` writes them all as PNG.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from rled_control.result import SimulationResult

__all__ = [
    "FIGURES",
    "plot_actuator_estimates",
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
    name = result.metadata.get("scenario_name")
    title = f"{what} — {name}" if name else what
    if result.truncated:
        how = "interrupted" if result.metadata.get("interrupted") else "diverged"
        title += f" ({how} at t = {result.t[-1]:.4g} s)" if result.t.size else f" ({how})"
    return title


def _figure(rows: int, columns: int = 1, *, height: float = 2.6) -> tuple[Figure, np.ndarray]:
    figure = Figure(
        figsize=(7.5 if columns == 1 else 10.0, 0.6 + height * rows), layout="constrained"
    )
    axes = figure.subplots(rows, columns, squeeze=False, sharex=True)
    return figure, axes


#: Metadata key of each true value: ``theta_J_true`` (set by :func:`rled_control.simulate`)
#: and the true motors under ``actuators`` (set by the simulator).
_TRUE_KEYS: dict[str, tuple[str, ...]] = {
    "theta_J": ("theta_J_true",),
    "L": ("actuators", "inductance"),
    "R": ("actuators", "resistance"),
    "K_E": ("actuators", "back_emf"),
    "K_N": ("actuators", "torque_constant"),
}


def _true_values(result: SimulationResult, key: str, size: int) -> np.ndarray | None:
    """The true values of a parameter from the result's metadata, if stored there."""
    values: Any = result.metadata
    for part in _TRUE_KEYS[key]:
        values = values.get(part) if isinstance(values, dict) else None
    if values is None:
        return None
    array = np.asarray(values, dtype=float).reshape(-1)
    return array if array.shape == (size,) else None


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


def plot_kinematic_estimates(result: SimulationResult) -> Figure:
    r"""The kinematic estimates :math:`\hat\theta_J(t)` (eq. 12), one panel per parameter.

    Dotted: the projection bounds (eq. 14); dashed: the true value, when the metadata has
    them (``theta_J_min``, ``theta_J_max``, ``theta_J_true``).
    """
    count = max(1, result.theta_J.shape[1])
    figure, axes = _figure(count, height=1.9)
    lower = result.metadata.get("theta_J_min")
    upper = result.metadata.get("theta_J_max")
    truth = _true_values(result, "theta_J", result.theta_J.shape[1])
    for j, name in enumerate(result.parameter_names):
        panel = axes[j, 0]
        panel.plot(result.t, result.theta_J[:, j], color="tab:blue", label="estimate")
        if truth is not None:
            panel.axhline(truth[j], color="tab:green", label="true", **_TRUE_STYLE)
        for bound, label in ((lower, "bounds"), (upper, None)):
            if bound is not None and np.isfinite(bound[j]):
                panel.axhline(float(bound[j]), label=label, **_BOUND_STYLE)
        _finish(panel, rf"$\hat\theta_J$ {name} [m]", legend=j == 0)
    axes[0, 0].set_title(_title(result, r"Kinematic estimates $\hat\theta_J$"))
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    return figure


#: (result field, true-value key, label) of the actuator estimates, in panel order.
_ACTUATOR_PANELS: tuple[tuple[str, str, str], ...] = (
    ("theta_K", "K_N", r"$\hat\theta_K$ (diag $\hat K_N$, eq. 13) [N·m/A]"),
    ("theta_KN_prime", "K_N", r"$\hat K'_N$ (eq. 40) [N·m/A]"),
    ("theta_L", "L", r"$\hat L$ (eq. 37) [H]"),
    ("theta_R", "R", r"$\hat R$ (eq. 38) [Ω]"),
    ("theta_KE", "K_E", r"$\hat K_E$ (eq. 39) [V·s/rad]"),
)


def plot_actuator_estimates(result: SimulationResult) -> Figure:
    r"""The actuator estimates over time, one panel each, one line per joint.

    :math:`\hat\theta_K` (diagonal of :math:`\hat K_N` in :math:`I_d`), :math:`\hat K'_N`,
    :math:`\hat L`, :math:`\hat R`, :math:`\hat K_E`; dashed: the true motor constants when the
    metadata has them (``actuators``). The paper's laws do not make these estimates
    converge to the truth; they only keep the Lyapunov function (43) decreasing.
    """
    figure, axes = _figure(3, 2, height=2.3)
    panels = axes.reshape(-1)
    for panel, (field, key, label) in zip(panels, _ACTUATOR_PANELS, strict=False):
        values = np.asarray(getattr(result, field))
        truth = _true_values(result, key, values.shape[1])
        for k, joint in enumerate(result.joint_names):
            (line,) = panel.plot(result.t, values[:, k], label=f"joint {k + 1} ({joint})")
            if truth is not None:
                panel.axhline(truth[k], color=line.get_color(), **_TRUE_STYLE)
        _finish(panel, label, legend=field == "theta_K")
        panel.tick_params(labelbottom=True)
        panel.set_xlabel(_TIME_LABEL)
    panels[-1].set_visible(False)
    figure.suptitle(_title(result, "Actuator estimates (dashed: true values)"))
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


#: File stem → figure function, in the order :func:`save_figures` writes them.
FIGURES: dict[str, Callable[[SimulationResult], Figure]] = {
    "position_errors": plot_position_errors,
    "currents": plot_currents,
    "kinematic_estimates": plot_kinematic_estimates,
    "actuator_estimates": plot_actuator_estimates,
    "voltages": plot_voltages,
}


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
        names: a subset of :data:`FIGURES` to write (default: all).

    Returns:
        The files written, in :data:`FIGURES` order.

    Raises:
        KeyError: an unknown figure name (the message lists the valid ones).
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    selected = list(FIGURES) if names is None else list(names)
    unknown = [name for name in selected if name not in FIGURES]
    if unknown:
        raise KeyError(f"unknown figure(s) {unknown}; available: {list(FIGURES)}")
    written = []
    for name in selected:
        figure = FIGURES[name](result)
        path = folder / f"{name}.png"
        figure.savefig(path, dpi=dpi)
        written.append(path)
    return written
