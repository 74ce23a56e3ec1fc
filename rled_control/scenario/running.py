"""Running: simulate a scenario (build its plant and controller, run the closed loop)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rled_control.scenario.resolution import ResolvedScenario
from rled_control.scenario.schema import Scenario

if TYPE_CHECKING:
    from rled_control.results.result import SimulationResult

__all__ = ["simulate"]


def simulate(
    scenario: Scenario | ResolvedScenario, *, progress: bool | None = None
) -> SimulationResult:
    """Simulate a scenario: build the plant and the controller, run the closed loop.

    Args:
        scenario: a scenario (resolved here) or an already resolved one.
        progress: show a progress bar (``None``: the simulator's default).

    Returns:
        The trajectory, with its :class:`~rled_control.results.record.RunRecord` (whose
        ``scenario`` holds the scenario's name, its complete YAML and the true θ_J).

    Raises:
        ConfigError: the scenario fails a model-level check.
        SimulationDivergedError: the closed loop diverged (its ``result`` is the partial
            trajectory).
    """
    from rled_control.simulation.run import run_closed_loop

    resolved = scenario.resolve() if isinstance(scenario, Scenario) else scenario
    return run_closed_loop(
        resolved.plant(),
        resolved.controller(),
        resolved.q0,
        resolved.scenario.horizon,
        resolved.simulation,
        progress=progress,
        scenario=resolved.record(),
    )
