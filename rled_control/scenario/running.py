"""Running: simulate a scenario (build its plant and controller, run the closed loop)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.scenario.resolution import ResolvedScenario
from rled_control.scenario.schema import Scenario

if TYPE_CHECKING:
    from rled_control.result import SimulationResult

__all__ = ["scenario_metadata", "simulate"]


def scenario_metadata(resolved: ResolvedScenario) -> dict[str, Any]:
    """The JSON-able description of a resolved scenario stored in a result's metadata."""
    arm, scenario = resolved.arm, resolved.scenario
    return {
        "scenario_name": scenario.name,
        "urdf_path": str(Path(arm.urdf_path).resolve()),
        "example_robot_data": scenario.robot.example_robot_data,
        "tip": arm.tip,
        "task_axes": arm.task_axes,
        "package_dirs": [str(p) for p in arm.package_dirs],
        "locked_joints": {k: float(v) for k, v in arm.locked_joints.items()},
        "gravity": [float(x) for x in arm.gravity],
        "scenario_yaml": scenario.to_yaml(),
        "theta_J_min": resolved.bounds.theta_J_min.tolist(),
        "theta_J_max": resolved.bounds.theta_J_max.tolist(),
        "theta_K_min": float(resolved.bounds.theta_K_min),
        "theta_J_true": resolved.theta_J_true.tolist(),
        "q0": resolved.q0.tolist(),
        "joint_lower_limits": [float(v) if np.isfinite(v) else None for v in arm.lower_limits],
        "joint_upper_limits": [float(v) if np.isfinite(v) else None for v in arm.upper_limits],
        "X0": resolved.arm.position(resolved.q0).tolist(),
        "saturation": {"name": scenario.saturation.name, **scenario.saturation.params},
    }


def simulate(
    scenario: Scenario | ResolvedScenario, *, progress: bool | None = None
) -> SimulationResult:
    """Simulate a scenario: build the plant and the SP-ID controller, run the closed loop.

    Args:
        scenario: a scenario (resolved here) or an already resolved one.
        progress: show a progress bar (``None``: the simulator's default).

    Returns:
        The trajectory, with ``metadata`` describing the scenario (see
        :func:`scenario_metadata`).

    Raises:
        ConfigError: the scenario fails a model-level check.
        SimulationDivergedError: the closed loop diverged (its ``result`` is the partial
            trajectory).
    """
    from rled_control.simulation import MeasurementNoise, run_closed_loop

    resolved = scenario.resolve() if isinstance(scenario, Scenario) else scenario
    config = resolved.scenario.simulation
    noise = None
    if config.noise is not None:
        noise = MeasurementNoise(**config.noise.model_dump())
    return run_closed_loop(
        resolved.plant(),
        resolved.controller(),
        resolved.q0,
        resolved.scenario.horizon,
        mode=config.mode,
        method=config.method,
        rtol=config.rtol,
        atol=config.atol,
        sample_rate=config.sample_rate,
        output_rate=config.output_rate,
        noise=noise,
        progress=progress,
        metadata=scenario_metadata(resolved),
    )
