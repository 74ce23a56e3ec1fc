"""The summary of a run: its key figures as ``summary.json`` holds them, and as a text table.

:func:`run_summary` is the JSON form of :func:`rled_control.results.summary.summarize`;
:func:`format_summary` is the two-column table ``rled-control run`` prints (and
:mod:`rled_control.commands.run` re-exports both).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rled_control.results.summary import summarize

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.results.result import SimulationResult

#: Error band of the "within 1 mm" figure [m].
TOLERANCE = 1e-3

__all__ = ["TOLERANCE", "format_summary", "run_summary"]


def run_summary(
    result: SimulationResult,
    tolerance: float = TOLERANCE,
    *,
    collisions: bool = True,
    arm: ArmModel | None = None,
) -> dict[str, Any]:
    """The key figures of a run, as ``summary.json`` holds them.

    The JSON form of :func:`rled_control.results.summary.summarize` (see
    :class:`~rled_control.results.summary.RunSummary` for every key). ``collisions`` (on, as
    ``rled-control run`` writes it) includes ``self_collision``, which loads the URDF's
    collision meshes; ``arm`` (the resolved scenario's) spares reloading the URDF.
    """
    return summarize(result, tolerance, collisions=collisions, arm=arm).to_dict()


def _format(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "[" + ", ".join(_format(v) for v in value) + "]"
    if isinstance(value, dict):
        return ", ".join(f"{k} {_format(v)}" for k, v in value.items())
    return str(value)


def _backend(summary: dict[str, Any]) -> str:
    """Which code computed the run, and why (``backend``, ``backend_reason``)."""
    name = summary.get("backend")
    if name is None:
        return "unknown (a record from before the choice)"
    path = "the compiled kernel" if name == "compiled" else "the Python path"
    return f"{path} ({summary.get('backend_reason')})"


def _path(summary: dict[str, Any]) -> str:
    """The reference path: its kind, T* and the planner's time (``path_kind``, ...)."""
    kind = summary.get("path_kind") or "none"
    if kind == "none":
        return "none (the constant set-point X_d)"
    text = f"{kind}, arrives at X_d at T* = {_format(summary.get('path_end_time'))} s"
    if summary.get("planning_time") is not None:
        text += f" (planned in {_format(summary['planning_time'])} s)"
    return text


def _engine_rows(engine: dict[str, Any]) -> list[tuple[str, str]]:
    """The rows of what a plant engine other than Pinocchio adds (``summary["engine"]``)."""
    effects = ", ".join(engine.get("effects") or []) or "none"
    rows = [
        (
            "plant engine",
            f"{engine.get('engine')} (step {_format(engine.get('timestep'))} s, "
            f"{engine.get('integrator')}; unmodelled effects: {effects})",
        )
    ]
    first = engine.get("first_contact")
    if isinstance(first, dict):
        pairs = "; ".join(" and ".join(pair) for pair in first.get("pairs", []))
        final = engine.get("final_contact")
        end = (
            "in contact at the end ("
            + "; ".join(" and ".join(pair) for pair in final.get("pairs", []))
            + f", {_format(final.get('normal_force'))} N)"
            if isinstance(final, dict)
            else "free at the end"
        )
        depth = 1e3 * float(engine.get("max_penetration") or 0.0)
        tolerance = 1e3 * float(engine.get("penetration_tolerance") or 0.0)
        verdict = "INTERPENETRATION" if engine.get("interpenetration") else "no interpenetration"
        rows.append(
            (
                "CONTACT",
                f"{pairs} at t = {_format(first.get('time'))} s; peak "
                f"{_format(engine.get('peak_contact_force'))} N, deepest {depth:.3g} mm "
                f"({verdict}: tolerance {tolerance:g} mm); {end}",
            )
        )
    elif engine.get("contacts") and engine.get("contact_pairs"):
        rows.append(("contact", f"none ({engine['contact_pairs']} geom pairs watched)"))
    elif engine.get("contacts"):
        rows.append(("contact", "none possible (the URDF has no <collision> geometry)"))
    if "peak_temperature_rise" in engine:
        rows.append(
            (
                "winding temperature",
                f"peak rise {_format(engine['peak_temperature_rise'])} K, at the end "
                f"{_format(engine.get('final_temperature_rise'))} K",
            )
        )
    return rows


def format_summary(summary: dict[str, Any]) -> str:
    """A two-column text table of :func:`run_summary`'s figures, units included.

    One row per estimate: its final value, the true value when known, and whether it kept
    its bounds and sign where its law requires them.
    """
    rows = [
        ("scenario", _format(summary.get("scenario"))),
        ("controller", _format(summary.get("controller"))),
        (
            "simulated",
            f"{_format(summary.get('simulated_time'))} s of {_format(summary.get('horizon'))} s"
            f" (wall time {_format(summary.get('wall_time'))} s)",
        ),
        ("computed by", _backend(summary)),
        ("reference path", _path(summary)),
        *(_engine_rows(summary["engine"]) if isinstance(summary.get("engine"), dict) else []),
        (
            "final |e|",
            f"{_format(summary.get('final_error_norm'))} m  "
            f"(e = {_format(summary.get('final_error'))} m)",
        ),
        (
            f"within {1e3 * summary.get('tolerance', TOLERANCE):g} mm",
            "never"
            if summary.get("settling_time") is None
            else f"from t = {_format(summary['settling_time'])} s",
        ),
        (
            "target",
            "reached"
            if summary.get("reached")
            else f"NOT REACHED ({summary.get('reason')}): {summary.get('reason_detail')}",
        ),
        ("final |I - I_d|", f"{_format(summary.get('final_current_error'))} A"),
        ("rms |I - I_d|", f"{_format(summary.get('rms_current_error'))} A"),
        (
            "peak |I|, |u|",
            f"{_format(summary.get('peak_current'))} A, {_format(summary.get('peak_voltage'))} V",
        ),
    ]
    if "final_believed_tip_error" in summary:
        rows.append(
            (
                "believed tip",
                f"|h(q, theta_J_hat) - X| = {_format(summary['final_believed_tip_error'])} m "
                "at the end",
            )
        )
    for name, unit in summary.get("estimate_units", {}).items():
        text = f"{_format(summary.get(name))} {unit}"
        if f"{name}_true" in summary:
            text += f" (true {_format(summary[f'{name}_true'])})"
        for key, what in ((f"{name}_in_bounds", "in bounds"), (f"{name}_positive", "> 0")):
            if key in summary:
                text += f"; {what}: {_format(summary[key])}"
        rows.append((f"{name} final", text))
    violations = summary.get("joint_limit_violations")
    if violations:
        rows.append(("JOINT LIMITS", "left by " + _format(violations) + " [rad or m]"))
    if summary.get("stop_contact"):
        rows.append(("hard stops", "touched by " + ", ".join(summary["stop_contact"])))
    for key, label, unit in (
        ("velocity_limit_exceeded", "VELOCITY LIMITS", "× the URDF limit"),
        ("rated_current_exceeded", "rated current", "× the rating"),
    ):
        if summary.get(key):
            rows.append((label, "peak " + _format(summary[key]) + f" {unit}"))
    collision = summary.get("self_collision")
    if isinstance(collision, dict):
        pair = " and ".join(collision["pair"])
        text = f"{pair} at t = {_format(collision['time'])} s"
        engine = summary.get("engine")
        if isinstance(engine, dict) and engine.get("first_contact"):
            text += " (the geometries overlap: on this engine, the CONTACT above)"
        rows.append(("SELF-COLLISION", text))
    elif isinstance(collision, str):
        rows.append(("self-collision", collision))
    interrupted = summary.get("interrupted")
    if interrupted:
        by = f"by {interrupted['signal']} " if interrupted.get("signal") else ""
        rows.append(
            (
                "INTERRUPTED",
                f"{by}at t = {_format(interrupted.get('time'))} s; the record is partial",
            )
        )
    elif summary.get("truncated"):
        label = "STALLED" if summary.get("reason") == "stalled" else "DIVERGED"
        rows.append((label, "the record is partial"))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
