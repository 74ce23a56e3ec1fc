"""Continuous time: an estimate that reaches its projection bound does not stall the solver.

The projections (14)-(15) put a kink in the right-hand side where an estimate reaches a bound.
The paper's case 1 with θ̂_J redrawn at zero error (the sweeps' zero level: bounds 10 % + 1 cm
around the truth) drives θ̂_J,2 onto its lower bound at about 0.88 s; before the loop moved
the estimate onto the bound and restarted the solver there, LSODA's steps collapsed to
nanoseconds and the run stopped as stalled, on the compiled path or with q(0) moved by a few
ulp on the Python path (which of them met the crawl was round-off).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rled_control.results.summary import summarize
from rled_control.scenario import Scenario, simulate
from rled_control.sweep import ConfigBase, SweepSpec
from rled_control.sweep.plan import plan_sweep
from rled_control.sweep.recipe import scenario_for_run

REPO = Path(__file__).resolve().parent.parent


def zero_error_case1(shift_ulps: int, backend: str) -> Scenario:
    """Case 1 with θ̂_J redrawn at zero error (seed 1), q(0) moved by ``shift_ulps`` ulp."""
    spec = SweepSpec(
        bases=[ConfigBase(config=str(REPO / "configs" / "paper_case1.yaml"))],
        kinematic_error=[0.0, 0.2],
        seeds=1,
    )
    run = next(r for r in plan_sweep(spec).runs if dict(r.columns)["kinematic_error"] == 0.0)
    scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
    q0 = np.asarray(scenario.resolve().q0, dtype=float)
    for _ in range(abs(shift_ulps)):
        q0 = np.nextafter(q0, np.sign(shift_ulps) * np.inf)
    state = scenario.initial_state.model_copy(update={"q0": tuple(q0.tolist()), "X0": None})
    simulation = scenario.simulation.model_copy(update={"backend": backend})
    return scenario.model_copy(update={"initial_state": state, "simulation": simulation})


@pytest.mark.parametrize("backend", ["auto", "python"])
@pytest.mark.parametrize("shift_ulps", [0, 3])
def test_an_estimate_reaching_its_bound_settles_instead_of_stalling(
    backend: str, shift_ulps: int
) -> None:
    """The run reaches 1 mm; θ̂_J stays within its bounds (to 1e-8) and ends on one."""
    scenario = zero_error_case1(shift_ulps, backend)
    result = simulate(scenario)
    assert result.divergence is None
    summary = summarize(result).to_dict()
    assert summary["reached"], summary["reason_detail"]
    bounds = scenario.resolve().controller_settings.bounds
    theta = np.asarray(result.estimates["theta_J"])
    assert np.all(theta >= bounds.theta_J_min - 1e-8) and np.all(theta <= bounds.theta_J_max + 1e-8)
    on_lower = np.isclose(theta[-1], bounds.theta_J_min, rtol=0.0, atol=1e-15)
    assert on_lower.any()


def test_both_paths_agree_through_the_restart() -> None:
    """The compiled and the Python path give the same run through the bound, to 1e-6."""
    compiled = simulate(zero_error_case1(0, "auto"))
    python = simulate(zero_error_case1(0, "python"))
    np.testing.assert_allclose(compiled.q, python.q, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(
        compiled.estimates["theta_J"], python.estimates["theta_J"], rtol=0.0, atol=1e-6
    )
