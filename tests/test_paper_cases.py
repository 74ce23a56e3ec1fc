"""The paper's two simulations (Section IV), end to end: config → load_scenario → simulate.

One continuous-time simulation per case, shared by the module's tests. The controller's own
properties are tested in ``test_spid.py``; here the configs must reproduce the paper's claims:
the task error converges (|e| ≤ 1 mm from t = 5 s, ≤ 0.2 mm at 10 s), θ̂_J stays within its
bounds and θ̂_K > 0, and the current loop obeys its error equation (42).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from rled_control.results.result import SimulationResult
from rled_control.scenario import Scenario, load_scenario, simulate

REPO = Path(__file__).resolve().parent.parent
CASES = ("paper_case1", "paper_case2")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def scenarios() -> dict[str, Scenario]:
    """Both paper configs, loaded and checked."""
    return {case: load_scenario(REPO / "configs" / f"{case}.yaml") for case in CASES}


@pytest.fixture(scope="module")
def results(scenarios: dict[str, Scenario]) -> dict[str, SimulationResult]:
    """One 10 s continuous-time simulation per case (shared by this module's tests)."""
    return {case: simulate(scenario, progress=False) for case, scenario in scenarios.items()}


@pytest.mark.parametrize("case", CASES)
def test_starts_at_X0_and_spans_the_horizon(case: str, results: dict) -> None:
    """The run starts at rest at the paper's X0 = (0.8, 0.32) m and lasts 10 s (A9, A10)."""
    result = results[case]
    np.testing.assert_allclose(result.X[0], [0.8, 0.32], atol=1e-9)
    np.testing.assert_allclose(result.X_d, [0.5, 0.55])
    np.testing.assert_allclose(result.qd[0], 0.0, atol=0.0)
    np.testing.assert_allclose(result.I[0], 0.0, atol=0.0)
    assert result.q[0, 1] > 0.0  # A9: the IK branch with q2 > 0
    assert result.t[-1] == pytest.approx(10.0) and not result.truncated


@pytest.mark.parametrize("case", CASES)
def test_error_within_1mm_from_5s(case: str, results: dict) -> None:
    """|e(t)| ≤ 1 mm for every t ≥ 5 s (paper Figs. 3 and 5)."""
    result = results[case]
    late = result.t >= 5.0
    assert np.max(result.error_norm[late]) <= 1e-3


@pytest.mark.parametrize("case", CASES)
def test_final_error_below_0_2mm(case: str, results: dict) -> None:
    """|e(10 s)| ≤ 0.2 mm."""
    assert results[case].error_norm[-1] <= 2e-4


@pytest.mark.parametrize("case", CASES)
def test_error_decays_from_its_start(case: str, results: dict) -> None:
    """The error norm at 10 s is at least 1000 times below its initial value (~0.38 m)."""
    result = results[case]
    assert result.error_norm[-1] <= 1e-3 * result.error_norm[0]


@pytest.mark.parametrize("case", CASES)
def test_current_error_follows_the_actuator_error_equation(
    case: str, results: dict, scenarios: dict
) -> None:
    r"""At rest, eq. (42) gives :math:`\tilde I = \mathrm{diag}(I_d)(\hat R - R)/(R + K_D)`.

    Near the set point İ_d, q̇ and y vanish, so the current error is set by the resistance
    estimate error alone; R̂ adapts at the rate L_R I_d² / (R + K_D), slowly for a small
    I_d. The simulated Ĩ(10 s) must match this quasi-steady value, and be below 2 % of |I_d|.
    """
    result = results[case]
    resolved = scenarios[case].resolve()
    R = resolved.actuators.resistance
    K_D = np.asarray(resolved.controller_settings.gains.K_D) * np.ones(R.shape)
    predicted = result.I_d[-1] * (result.theta_R[-1] - R) / (R + K_D)
    current_error = result.current_error[-1]
    np.testing.assert_allclose(current_error, predicted, rtol=0.05, atol=1e-4)
    assert np.all(np.abs(current_error) <= 0.02 * np.abs(result.I_d[-1]))


@pytest.mark.parametrize("case", CASES)
def test_current_error_shrinks_after_the_transient(case: str, results: dict) -> None:
    """|Ĩ| at 10 s is below its value at 1 s and far below the start-up peak."""
    result = results[case]
    norm = np.linalg.norm(result.current_error, axis=1)
    at_1s = norm[np.searchsorted(result.t, 1.0)]
    assert norm[-1] < at_1s
    assert norm[-1] < 0.05 * np.max(norm)


@pytest.mark.parametrize("case", CASES)
def test_theta_J_inside_bounds_throughout(case: str, results: dict, scenarios: dict) -> None:
    """θ̂_J(t) ∈ [θ_min, θ_max] at every output sample (projection (14), A7)."""
    result = results[case]
    bounds = scenarios[case].resolve().controller_settings.bounds
    assert np.all(result.theta_J >= bounds.theta_J_min - 1e-12)
    assert np.all(result.theta_J <= bounds.theta_J_max + 1e-12)


@pytest.mark.parametrize("case", CASES)
def test_theta_K_positive_throughout(case: str, results: dict) -> None:
    """θ̂_K(t) > 0 at every output sample (projection (15)), so K̂_N stays invertible."""
    assert np.all(results[case].theta_K > 0.0)


@pytest.mark.parametrize("case", CASES)
def test_record_describes_the_scenario(case: str, results: dict, scenarios: dict) -> None:
    """The result's record holds the absolute URDF, the task map and the scenario's YAML."""
    record = results[case].record
    arm = record.arm
    assert Path(arm.urdf_path).is_absolute() and Path(arm.urdf_path).is_file()
    assert (arm.tip, arm.task_axes) == ("tip", "xy")
    assert arm.gravity == (0.0, -9.81, 0.0)
    assert arm.locked_joints == {} and isinstance(arm.package_dirs, tuple)
    assert record.scenario is not None and record.name == case
    assert Scenario.from_yaml_text(record.scenario.yaml) == scenarios[case]
    theta_J = record.controller.estimate("theta_J")
    assert theta_J.lower == (0.1, 0.1, -0.5) and theta_J.upper == (1.0, 1.2, 0.5)
    resolved = scenarios[case].resolve()
    truth = record.true_values(theta_J)
    assert truth is not None
    np.testing.assert_array_equal(truth, resolved.theta_J_true)


def test_cases_differ_only_in_their_estimates() -> None:
    """Case 2 repeats case 1 with other initial estimates ("the same control parameters")."""
    one, two = (yaml.safe_load((REPO / "configs" / f"{c}.yaml").read_text()) for c in CASES)
    for data in (one, two):
        for key in ("name", "description", "estimates"):
            data.pop(key)
    assert one == two


@pytest.mark.parametrize("case", CASES)
def test_initial_kinematic_estimates_follow_assumption_A4(case: str, scenarios: dict) -> None:
    r"""θ̂_J(0) = (l̂1, l̂2 + l̂_o cos q̂0, l̂_o sin q̂0) from the paper's wrong l̂1, l̂2, l̂_o, q̂0."""
    l1, l2, lo, q0 = {"paper_case1": (0.5, 0.5, 0.25, 45.0), "paper_case2": (0.6, 0.6, 0.35, 60.0)}[
        case
    ]
    expected = [l1, l2 + lo * np.cos(np.radians(q0)), lo * np.sin(np.radians(q0))]
    resolved = scenarios[case].resolve()
    assert resolved.regressor.names == ("joint2.x", "tip_joint.x", "tip_joint.y")
    np.testing.assert_allclose(resolved.controller_settings.estimates.theta_J, expected, rtol=1e-12)
