"""The worked examples configs/ur5.yaml and configs/panda.yaml regulate as they claim."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rled_control.results.summary import summarize
from rled_control.scenario import load_scenario, simulate

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_worked_config_converges_with_estimates_in_bounds(name: str) -> None:
    """|e| ≤ 1 mm at the end and from some time on; θ̂_J stays in bounds, θ̂_K > 0.

    The config's initial estimates are the stated relative errors away from the truth: at
    least 10 % and at most 20 % for the link lengths, 15-30 % for the motor constants.
    """
    scenario = load_scenario(CONFIGS / f"{name}.yaml")
    resolved = scenario.resolve()
    truth = resolved.theta_J_true
    kinematic = np.abs(resolved.controller_settings.estimates.theta_J / truth - 1.0)
    assert np.all((kinematic >= 0.1 - 1e-3) & (kinematic <= 0.2 + 1e-3))
    motors = np.abs(
        resolved.controller_settings.estimates.theta_R / resolved.actuators.resistance - 1.0
    )
    assert np.all((motors >= 0.15 - 1e-3) & (motors <= 0.3 + 1e-3))
    result = simulate(resolved, progress=False)
    summary = summarize(result).to_dict()
    assert np.linalg.norm(result.X[0] - result.X_d) >= 0.3
    assert summary["final_error_norm"] <= 1e-3
    assert summary["settling_time"] is not None and summary["settling_time"] < scenario.horizon
    assert summary["theta_J_in_bounds"] is True
    assert summary["theta_K_positive"] is True
