"""The report of a sweep: ``report.md`` with the headline tables, and its figures.

**Success** is a run that finished (``status`` ``ok``) and ``reached`` the target: its error
entered the tolerance band and stayed there until the horizon. The success fraction of a
group is over its *finished* runs (``ok``, ``diverged``, ``stalled``, ``error``; an
``interrupted`` run has no result yet). The settling-time median and 90th percentile are
over the group's successful runs; the final-error median over its runs with a final error.

The headline has one table per varied axis (every level of it, split by base when there are
several bases); then why the other runs did not succeed (each ``status`` and ``reason`` with
its count and one run's ``reason_detail``: a finished run that did not reach says why, e.g.
``still_converging``). The figures, written beside ``report.md``:

* ``success_rate.png`` — the success fraction against each varied axis, a line per base;
* ``settling_time.png`` — the fraction of a level's finished runs settled by each time (the
  empirical CDF of the settling time, ending at the success fraction), a line per level of
  the first varied axis, a panel per base;
* ``final_error.png`` — the final error of every run against the first numeric axis (or the
  run's index), coloured by base, marked by outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from rled_control.sweep.rows import DIVERGED, ERROR, INTERRUPTED, OK, STALLED, STATUSES
from rled_control.sweep.storage import writing

if TYPE_CHECKING:
    import pandas as pd

    from rled_control.sweep.plan import SweepPlan

#: The report's file name.
REPORT_FILE = "report.md"
#: The figures' file names.
FIGURE_FILES = ("success_rate.png", "settling_time.png", "final_error.png")
#: Failure reasons listed in the report.
REASONS_SHOWN = 10
_DPI = 110


def success_table(frame: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """The headline statistics of ``frame`` per level of the columns ``by``.

    Columns: ``by``, ``runs`` (finished), ``reached``, ``success`` (fraction),
    ``diverged``, ``stalled``, ``error``, ``interrupted``, ``settling_median`` and
    ``settling_p90`` [s], ``final_error_median`` [m].
    """
    import pandas as pd

    records = []
    groups = frame.groupby(list(by), sort=True, dropna=False) if by else [((), frame)]
    for key, group in groups:
        levels = key if isinstance(key, tuple) else (key,)
        finished = group[group["status"] != INTERRUPTED]
        success = finished[(finished["status"] == OK) & finished["reached"].astype(bool)]
        settling = success["settling_time"].dropna().to_numpy(dtype=float)
        final = finished["final_error_norm"].dropna().to_numpy(dtype=float)
        records.append(
            {
                **dict(zip(by, levels, strict=True)),
                "runs": len(finished),
                "reached": len(success),
                "success": len(success) / len(finished) if len(finished) else float("nan"),
                "diverged": int((group["status"] == DIVERGED).sum()),
                "stalled": int((group["status"] == STALLED).sum()),
                "error": int((group["status"] == ERROR).sum()),
                "interrupted": int((group["status"] == INTERRUPTED).sum()),
                "settling_median": float(np.median(settling)) if settling.size else float("nan"),
                "settling_p90": (
                    float(np.percentile(settling, 90)) if settling.size else float("nan")
                ),
                "final_error_median": float(np.median(final)) if final.size else float("nan"),
            }
        )
    return pd.DataFrame.from_records(records)


def headline_tables(
    frame: pd.DataFrame, axes: Sequence[str]
) -> list[tuple[str, list[str], pd.DataFrame]]:
    """``(title, grouping columns, table)`` per varied axis (split by base if it varies)."""
    others = [axis for axis in axes if axis != "base"]
    split = ["base"] if "base" in axes else []
    if not others:
        return [("all runs" if not split else "per base", split, success_table(frame, split))]
    tables = []
    for axis in others:
        by = [*split, axis]
        tables.append((f"per {' and '.join(by)}", by, success_table(frame, by)))
    return tables


def _text(value: Any, unit_scale: float = 1.0) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "–"
    if isinstance(value, float):
        return f"{value * unit_scale:.3g}"
    return str(value)


def markdown_table(table: pd.DataFrame, by: Sequence[str]) -> str:
    """A headline table as Markdown (times in s, final errors in mm)."""
    header = [*by, "runs", "success", "diverged", "stalled", "error", "settling median [s]"]
    header += ["settling p90 [s]", "final ‖e‖ median [mm]"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for record in table.to_dict("records"):
        cells = [_text(record[name]) for name in by]
        success = record["success"]
        cells.append(str(record["runs"]))
        cells.append(
            "–" if not np.isfinite(success) else f"{100 * success:.0f} % ({record['reached']})"
        )
        cells += [str(record["diverged"]), str(record["stalled"]), str(record["error"])]
        cells += [_text(record["settling_median"]), _text(record["settling_p90"])]
        cells.append(_text(record["final_error_median"], 1e3))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _numeric(frame: pd.DataFrame, axis: str) -> bool:
    import pandas as pd

    return axis != "base" and pd.api.types.is_numeric_dtype(frame[axis])


def _success_figure(frame: pd.DataFrame, axes: Sequence[str]) -> Figure:
    others = [axis for axis in axes if axis != "base"] or ["base"]
    figure = Figure(figsize=(max(4.2 * len(others), 6.0), 3.6), layout="constrained")
    panels = figure.subplots(1, len(others), squeeze=False)[0]
    for panel, axis in zip(panels, others, strict=True):
        by = ["base", axis] if axis != "base" else ["base"]
        table = success_table(frame, by)
        for base, rows in table.groupby("base", sort=False):
            levels = rows[axis] if axis != "base" else rows["base"]
            x = levels.to_numpy() if _numeric(frame, axis) else [str(v) for v in levels]
            panel.plot(x, 100 * rows["success"].to_numpy(), marker="o", label=str(base))
        panel.set_xlabel(axis)
        panel.set_ylabel("success [%]")
        panel.set_ylim(-5, 105)
        panel.grid(True, alpha=0.3)
    panels[0].legend(fontsize="small")
    figure.suptitle("success rate (reached and stayed within the tolerance)")
    return figure


def _settling_figure(frame: pd.DataFrame, axes: Sequence[str]) -> Figure:
    bases = list(dict.fromkeys(frame["base"]))
    level_axis = next((axis for axis in axes if axis != "base"), None)
    figure = Figure(figsize=(max(4.2 * len(bases), 6.0), 3.6), layout="constrained")
    panels = figure.subplots(1, len(bases), squeeze=False, sharey=True)[0]
    finished = frame[frame["status"] != INTERRUPTED]
    for panel, base in zip(panels, bases, strict=True):
        runs = finished[finished["base"] == base]
        groups = runs.groupby(level_axis, sort=True) if level_axis else [("all", runs)]
        for level, group in groups:
            success = group[(group["status"] == OK) & group["reached"].astype(bool)]
            times = np.sort(success["settling_time"].dropna().to_numpy(dtype=float))
            if times.size:
                fraction = np.arange(0, times.size + 1) / len(group)
                label = f"{level_axis} = {level}" if level_axis else "all"
                panel.step(np.r_[times[0], times], 100 * fraction, where="post", label=label)
        panel.set_title(str(base))
        panel.set_ylim(0, 102)
        panel.set_xlabel("settling time [s]")
        panel.grid(True, alpha=0.3)
        if panel.has_data():
            panel.legend(fontsize="small")
    panels[0].set_ylabel("runs settled by then [%]")
    return figure


def _final_error_figure(frame: pd.DataFrame, axes: Sequence[str]) -> Figure:
    axis = next((a for a in axes if _numeric(frame, a)), None)
    figure = Figure(figsize=(6.5, 4.0), layout="constrained")
    panel = figure.subplots()
    rng = np.random.default_rng(0)  # jitter only, so points of one level do not overlap
    levels = np.unique(frame[axis].to_numpy(dtype=float)) if axis else np.array([0.0])
    spacing = float(np.min(np.diff(levels))) if levels.size > 1 else 1.0
    markers = {"reached": "o", "not reached": "x", DIVERGED: "^", STALLED: "v"}
    for index, (base, runs) in enumerate(frame.groupby("base", sort=False)):
        x = runs[axis].to_numpy(dtype=float) if axis else runs.index.to_numpy(dtype=float)
        if axis:
            x = x + rng.uniform(-0.15, 0.15, size=x.size) * spacing
        status = runs["status"].to_numpy()
        outcome = np.where(
            np.isin(status, (DIVERGED, STALLED)),
            status,
            np.where(runs["reached"].astype(bool), "reached", "not reached"),
        )
        for name, marker in markers.items():
            chosen = (outcome == name) & runs["final_error_norm"].notna().to_numpy()
            if chosen.any():
                panel.scatter(
                    x[chosen],
                    runs["final_error_norm"].to_numpy(dtype=float)[chosen],
                    marker=marker,
                    s=14,
                    color=f"C{index}",
                    alpha=0.7,
                    label=f"{base}, {name}",
                )
    panel.set_yscale("log")
    panel.set_xlabel(axis or "run")
    panel.set_ylabel("final ‖e‖ [m]")
    panel.grid(True, alpha=0.3, which="both")
    if panel.has_data():
        panel.legend(fontsize="small")
    return figure


def _cell(text: Any, width: int = 160) -> str:
    shown = str(text).replace("|", "\\|").replace("\n", " ")
    return shown if len(shown) <= width else shown[: width - 1] + "…"


def _reasons(frame: pd.DataFrame) -> list[str]:
    """The "why not" section: each status and reason of the finished runs that did not succeed."""
    finished = frame[frame["status"] != INTERRUPTED]
    missed = finished[~((finished["status"] == OK) & finished["reached"].astype(bool))]
    if not len(missed):
        return []
    lines = [
        "## Why the other runs did not succeed",
        "",
        "| status | reason | runs | one run's detail |",
        "|---|---|---|---|",
    ]
    groups = missed.groupby(["status", "reason"], dropna=False, sort=False)
    counted = sorted(groups, key=lambda item: (-len(item[1]), str(item[0])))
    for (status, reason), runs in counted[:REASONS_SHOWN]:
        detail = runs["reason_detail"].dropna()
        example = _cell(detail.iloc[0]) if len(detail) else "–"
        lines.append(f"| {status} | {_cell(reason)} | {len(runs)} | {example} |")
    if len(counted) > REASONS_SHOWN:
        lines.append(f"| … | {len(counted) - REASONS_SHOWN} more reasons | | |")
    return [*lines, ""]


def write_figures(frame: pd.DataFrame, axes: Sequence[str], folder: Path) -> list[Path]:
    """Write :data:`FIGURE_FILES` into ``folder``; return the files written."""
    written = []
    builders = (_success_figure, _settling_figure, _final_error_figure)
    for name, build in zip(FIGURE_FILES, builders, strict=True):
        path = Path(folder) / name
        figure = build(frame, axes)
        with writing(path, "figure"):
            figure.savefig(path, dpi=_DPI)
        written.append(path)
    return written


def write_report(frame: pd.DataFrame, plan: SweepPlan, folder: str | Path) -> Path:
    """Write ``report.md`` and its figures into ``folder``; return the report's path."""
    folder = Path(folder)
    spec = plan.spec
    counts = {status: int((frame["status"] == status).sum()) for status in STATUSES}
    lines = [f"# Sweep `{spec.sweep_name}`", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [
        f"{len(frame)} runs: " + ", ".join(f"{n} {s}" for s, n in counts.items() if n) + ".",
        f"Bases: {', '.join(f'`{base.label}`' for base in spec.bases)}. "
        f"Varied: {', '.join(f'`{a}`' for a in plan.axes) or 'nothing'}"
        + (f"; seeds: {len(spec.seed_levels or ())}" if spec.seeds is not None else "")
        + (f"; random draws: {spec.random.count}" if spec.random is not None else "")
        + ".",
        f"Success: status `ok` and the error within {spec.tolerance * 1e3:g} mm from the "
        "settling time to the horizon; fractions over finished runs, settling times over "
        "successful runs.",
        "",
    ]
    if counts[INTERRUPTED]:
        lines += [
            f"**{counts[INTERRUPTED]} runs did not finish** (the sweep was interrupted): run the "
            "same sweep again into this folder to resume.",
            "",
        ]
    for title, by, table in headline_tables(frame, plan.axes):
        lines += [f"## Success {title}", "", markdown_table(table, by), ""]
    lines += _reasons(frame)
    figures = write_figures(frame, plan.axes, folder)
    lines += ["## Figures", ""]
    lines += [f"![{path.stem.replace('_', ' ')}]({path.name})" for path in figures]
    lines += ["", "The table: `runs.parquet` (one row per run); the spec: `spec.yaml`.", ""]
    path = folder / REPORT_FILE
    with writing(path, "report"):
        path.write_text("\n".join(lines), encoding="utf-8")
    return path
