"""The default rules (motors, damping, gains, estimate draws): their stated properties.

Checked on the paper's 2-link arm and a copy with every link mass and inertia doubled, and
on the scalar closed loop the gain rule is derived from (:func:`scalar_loop_roots`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.actuators import Actuators
from rled_control.builder import scenario_from_arm, start_configuration
from rled_control.defaults import (
    COMPOSITE_RATE_RATIO,
    FILTER_RATIO,
    INTEGRAL_RATE,
    NOMINAL_ACCELERATION,
    OUTER_RATE_RATIO,
    RATED_CURRENT,
    VELOCITY_RATIO,
    DefaultGains,
    composite_gain,
    default_actuators,
    default_damping,
    default_gains,
    gravity_torque_bound,
    joint_inertia_bound,
    scalar_loop_roots,
    workspace_sample,
)
from rled_control.errors import InvalidParameterError
from rled_control.kinematics import KinematicRegressor
from rled_control.uncertainty import draw_estimates
from tests.arms import PAPER_URDF

PAPER: dict[str, Any] = {"tip": "tip", "task_axes": "xy", "gravity": (0.0, -9.81, 0.0)}


def _doubled_urdf(text: str) -> str:
    """The URDF text with every mass and inertia entry doubled."""

    def double(match: re.Match[str]) -> str:
        return f'{match.group(1)}="{2.0 * float(match.group(2))!r}"'

    return re.sub(r'\b(value|ixx|iyy|izz|ixy|ixz|iyz)="([^"]+)"', double, text)


@pytest.fixture(scope="module")
def arms(tmp_path_factory: pytest.TempPathFactory) -> tuple[ArmModel, ArmModel]:
    """The paper's arm and the same arm with doubled link masses and inertias."""
    folder = Path(tmp_path_factory.mktemp("doubled"))
    doubled = folder / "doubled.urdf"
    doubled.write_text(_doubled_urdf(PAPER_URDF.read_text()))
    return ArmModel.from_urdf(PAPER_URDF, **PAPER), ArmModel.from_urdf(doubled, **PAPER)


def _gains(arm: ArmModel, actuators: Actuators) -> DefaultGains:
    return default_gains(
        arm,
        start=start_configuration(arm),
        parameter_count=KinematicRegressor(arm).l,
        inductance=actuators.inductance,
        resistance=actuators.resistance,
        back_emf=actuators.back_emf,
        torque_constant=actuators.torque_constant,
    )


def test_doubling_every_link_mass_doubles_gains_motors_and_damping(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """K_I, K_v, k_p, K_N, K_E and B scale with the masses; α, Λ and γ do not."""
    arm, heavy = arms
    np.testing.assert_allclose(heavy.mass_matrix(np.ones(2)), 2 * arm.mass_matrix(np.ones(2)))
    motors, heavy_motors = default_actuators(arm), default_actuators(heavy)
    np.testing.assert_allclose(heavy_motors.torque_constant, 2 * motors.torque_constant)
    np.testing.assert_allclose(heavy_motors.back_emf, 2 * motors.back_emf)
    np.testing.assert_allclose(heavy_motors.resistance, motors.resistance)
    np.testing.assert_allclose(default_damping(heavy), 2 * default_damping(arm))
    gains, heavy_gains = _gains(arm, motors), _gains(heavy, motors)
    for name in ("K_I", "K_v", "k_p"):
        np.testing.assert_allclose(getattr(heavy_gains.gains, name), 2 * getattr(gains.gains, name))
    for name in ("alpha", "Lambda"):
        np.testing.assert_allclose(getattr(heavy_gains.gains, name), getattr(gains.gains, name))
    assert heavy_gains.gamma == pytest.approx(gains.gamma)


def test_rated_current_holds_twice_gravity_and_the_nominal_acceleration(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """K_N I_rated ≥ 2 max|g_j| and ≥ M̄_j q̈_nom, with equality for one of the two."""
    arm = arms[0]
    torque = RATED_CURRENT * default_actuators(arm).torque_constant
    gravity = 2.0 * gravity_torque_bound(arm)
    inertial = NOMINAL_ACCELERATION * joint_inertia_bound(arm)
    assert np.all(torque >= gravity - 1e-12) and np.all(torque >= inertial - 1e-12)
    np.testing.assert_allclose(torque, np.maximum(gravity, inertial))


def test_alpha_sets_the_start_rate_and_lambda_bounds_every_outer_rate(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """α σ_min(J(q0))² = 3 r, and α σ_max(J(q))² < Λ K_v/(K_v + K_I) over the sample (Routh)."""
    arm = arms[0]
    gains = _gains(arm, default_actuators(arm)).gains
    q0 = start_configuration(arm)
    sigma = np.linalg.svd(arm.jacobian(q0), compute_uv=False)
    assert gains.alpha * sigma[-1] ** 2 == pytest.approx(OUTER_RATE_RATIO * INTEGRAL_RATE)
    routh = np.min(gains.Lambda * gains.K_v / (gains.K_v + gains.K_I))
    for q in [q0, *workspace_sample(arm)]:
        assert gains.alpha * np.linalg.norm(arm.jacobian(q), 2) ** 2 < routh
    assert np.all(gains.K_I / (gains.K_v / gains.Lambda) >= INTEGRAL_RATE * (1 - 1e-12))


def test_scalar_loop_is_damped_and_its_slowest_rate_is_the_integral_rate() -> None:
    """For every outer rate in [3r, A] the roots have ζ ≥ 0.3 and the slowest is ≥ 0.95 r."""
    r = INTEGRAL_RATE
    for fastest in (10 * OUTER_RATE_RATIO * r, 30 * OUTER_RATE_RATIO * r):
        for a in np.geomspace(OUTER_RATE_RATIO * r, fastest, 12):
            roots = scalar_loop_roots(a, r, VELOCITY_RATIO * fastest, FILTER_RATIO * fastest)
            assert np.all(roots.real < 0)
            assert np.min(-roots.real) >= 0.95 * r
            assert np.min(-roots.real / np.abs(roots)) >= 0.3


def test_scalar_loop_explains_the_papers_alpha_limit() -> None:
    """With the paper's Λ = 12, K_v = 1000, K_I = 260: stable at α j² = 5·0.8, not at 20·0.8."""
    damping = 1000.0 / 12.0  # D = K_v/Λ, per unit of the joint inertia
    integral = 260.0 / damping  # r = K_I / D
    assert np.all(scalar_loop_roots(5 * 0.8, integral, damping, 12.0).real < 0)
    assert np.any(scalar_loop_roots(20 * 0.8, integral, damping, 12.0).real > 0)
    # the Routh bound a < Λ K_v / (K_v + K_I) = 9.5 separates the two
    assert 5 * 0.8 < 12.0 * 1000.0 / 1260.0 < 20 * 0.8


def test_estimate_draws_have_the_stated_error_and_bounds_contain_truth_and_estimate() -> None:
    """|θ̂/θ − 1| ∈ [σ/2, σ] for every drawn estimate; θ_min < θ, θ̂ < θ_max."""
    theta = np.array([0.4318, 0.605, 0.1, -0.2, 0.05])
    motors = Actuators.uniform(4, 0.08, 2.0, 5.0, 5.0)
    for seed in range(20):
        drawn = draw_estimates(theta, motors, 0.2, 0.3, seed)
        np.testing.assert_array_less(0.1 - 1e-12, np.abs(drawn.theta_J / theta - 1))
        np.testing.assert_array_less(np.abs(drawn.theta_J / theta - 1), 0.2 + 1e-12)
        for name, true in (
            ("inductance", motors.inductance),
            ("resistance", motors.resistance),
            ("back_emf", motors.back_emf),
            ("torque_constant", motors.torque_constant),
        ):
            error = np.abs(getattr(drawn, name) / true - 1)
            assert np.all((error >= 0.15 - 1e-12) & (error <= 0.3 + 1e-12)), name
        for value in (theta, drawn.theta_J):
            np.testing.assert_array_less(drawn.theta_J_min, value)
            np.testing.assert_array_less(value, drawn.theta_J_max)


def test_estimate_draws_are_seeded_and_check_the_error() -> None:
    """The same seed gives the same draws, another seed others; an error ≥ 1 is refused."""
    theta = np.array([0.4, 0.6])
    motors = Actuators.uniform(2, 0.08, 2.0, 5.0, 5.0)
    first, again = (
        draw_estimates(theta, motors, 0.2, 0.3, 7),
        draw_estimates(theta, motors, 0.2, 0.3, 7),
    )
    other = draw_estimates(theta, motors, 0.2, 0.3, 8)
    np.testing.assert_array_equal(first.theta_J, again.theta_J)
    np.testing.assert_array_equal(first.torque_constant, again.torque_constant)
    assert not np.array_equal(first.theta_J, other.theta_J)
    with pytest.raises(InvalidParameterError):
        draw_estimates(theta, motors, 1.0, 0.3, 0)


def test_scenario_from_arm_is_reproducible(arms: tuple[ArmModel, ArmModel]) -> None:
    """Two builds with the same seed write the same YAML; the YAML reads back equal."""
    arm = arms[0]
    target = arm.position(start_configuration(arm)) + np.array([0.2, 0.25])
    target = target.tolist()
    one = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=4)
    two = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=4)
    assert one.to_yaml() == two.to_yaml()
    other = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=5)
    assert other.to_yaml() != one.to_yaml()
    assert type(one).from_yaml_text(one.to_yaml()).to_yaml() == one.to_yaml()


def test_scenario_from_arm_is_the_builder(arms: tuple[ArmModel, ArmModel]) -> None:
    """Scenario.from_arm gives the same scenario as builder.scenario_from_arm."""
    from rled_control.builder import scenario_from_arm
    from rled_control.scenario import Scenario

    arm = arms[0]
    target = arm.position(start_configuration(arm)) + np.array([0.2, 0.25])
    options = {"kinematic_error": 0.2, "actuator_error": 0.3, "seed": 3}
    assert Scenario.from_arm(arm, target, **options) == scenario_from_arm(arm, target, **options)


def test_composite_rule_on_the_paper_arm_is_worked_out_by_hand(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """The composite rule on the paper's arm and gains: Γ = c_Γ r / (L₁ σ̄_h²) = 15.6.

    By hand: Y_h = [R₁e_x, R₁₂e_x, R₁₂e_y], so Y_h Y_hᵀ = I + (R₁e_x)(R₁e_x)ᵀ has
    λ_max = 2 at every q; r = K_I Λ / K_v = 260 · 12 / 1000 = 3.12 1/s, L₁ = 1.
    """
    from tests import spid_setup as paper

    arm = arms[0]
    rule = composite_gain(arm, KinematicRegressor(arm), paper.gains(), start=paper.initial_joints())
    assert rule.position_sigma_squared == pytest.approx(2.0, abs=1e-12)
    assert rule.integral_rate == pytest.approx(3.12, rel=1e-12)
    assert rule.Gamma == pytest.approx(COMPOSITE_RATE_RATIO * 3.12 / 2.0, rel=1e-12)
    assert rule.identification_rate == pytest.approx(COMPOSITE_RATE_RATIO * 3.12, rel=1e-12)
    doubled_L1 = composite_gain(arm, KinematicRegressor(arm), paper.gains(L_1=2.0))
    assert doubled_L1.Gamma == pytest.approx(rule.Gamma / 2.0)  # the rate is L₁ Γ σ̄_h²
    with pytest.raises(InvalidParameterError, match="rate_ratio"):
        composite_gain(arm, KinematicRegressor(arm), paper.gains(), rate_ratio=0.0)
