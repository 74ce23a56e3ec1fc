"""``rled-control info --urdf PATH | --robot NAME --tip FRAME``: the summary of an arm model.

Prints the chain's size (n joints, m task axes), its joints with types and limits, the tip,
gravity, the moving mass, locked joints, links without inertia, and the kinematic parameters
θ_J of the regressor (nominal values, unidentifiable and merged ones). The URDF may also be
given as a positional argument (``rled-control info URDF --tip FRAME``).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from rled_control.commands.arm_options import add_arm_arguments, arm_from_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    add_arm_arguments(parser, positional=True)


def _limit(value: float, prismatic: bool) -> str:
    if not math.isfinite(value):
        return "-inf" if value < 0 else "+inf"
    return f"{value:.4g}" if prismatic else f"{value:.4g} ({math.degrees(value):.1f}°)"


def _table(rows: list[tuple[str, ...]], header: tuple[str, ...]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    return "\n".join(
        ("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True))).rstrip()
        for r in [header, *rows]
    )


def describe(arm: Any) -> str:
    """The text summary of an :class:`~rled_control.arm.model.ArmModel` (and its regressor)."""
    model = arm.pinocchio_model
    moving_mass = float(sum(inertia.mass for inertia in model.inertias[1:]))
    lines = [
        f"robot        {arm.urdf.robot_name}",
        f"urdf         {arm.urdf_path}",
        f"tip          {arm.tip}",
        f"task axes    {arm.task_axes}  (m = {arm.m})",
        f"joints       n = {arm.n}",
        f"gravity      {np.asarray(arm.gravity).tolist()} m/s²",
        f"moving mass  {moving_mass:.6g} kg  (bodies moved by the chain's joints)",
        "",
        _table(
            [
                (
                    str(k + 1),
                    name,
                    kind,
                    _limit(float(arm.lower_limits[k]), kind == "prismatic"),
                    _limit(float(arm.upper_limits[k]), kind == "prismatic"),
                )
                for k, (name, kind) in enumerate(zip(arm.joint_names, arm.joint_types, strict=True))
            ],
            ("#", "joint", "type", "lower [rad|m]", "upper [rad|m]"),
        ),
    ]
    if arm.locked_joints:
        locked = ", ".join(f"{k} = {v:g}" for k, v in arm.locked_joints.items())
        lines += ["", f"locked       {locked}"]
    without = arm.links_without_inertia()
    if without:
        lines += ["", f"no inertia   {', '.join(without)} (moving links without <inertial>)"]
    if arm.inertia_problems:
        lines.append("")
        lines += [
            f"inertia      link '{problem.link}': {'; '.join(problem.problems)} (used as written)"
            for problem in arm.inertia_problems
        ]
    lines += ["", _regressor_summary(arm)]
    return "\n".join(lines)


def _regressor_summary(arm: Any) -> str:
    try:
        from rled_control.kinematics import KinematicRegressor
    except ImportError:
        return "kinematic parameters: (the kinematic regressor is not available)"
    regressor = KinematicRegressor(arm)
    names = tuple(regressor.names)
    nominal = np.asarray(regressor.theta_nominal, dtype=float)
    lines = [
        f"kinematic parameters theta_J (l = {len(names)}), J(q) qd = Y_J(q, qd) theta_J"
        + (" + Y0(q, qd)" if "prismatic" in arm.joint_types else ""),
        _table(
            [(name, f"{value:.6g}") for name, value in zip(names, nominal, strict=True)],
            ("parameter", "nominal [m]"),
        ),
    ]
    dropped = tuple(getattr(regressor, "dropped", ()))
    merged = tuple(getattr(regressor, "merged", ()))
    if dropped:
        lines.append(f"  unidentifiable (left out): {', '.join(dropped)}")
    for group in merged:
        lines.append(f"  merged (only their sum is identifiable): {' + '.join(group)}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Load the arm and print its summary."""
    print(describe(arm_from_arguments(args)))
    return 0
