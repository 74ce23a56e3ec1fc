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
from rled_control.design.defaults import (
    BARRIER_STRENGTH_RATIO,
    BARRIER_WIDTH_MAX,
    BARRIER_WIDTH_RATIO,
    COMPOSITE_RATE_RATIO,
    CURRENT_STEP_FRACTION,
    FILTER_RATIO,
    INTEGRAL_RATE,
    LEAST_DAMPING,
    MINIMUM_TORQUE,
    NOMINAL_ACCELERATION,
    NOMINAL_JOINT_SPEED,
    OUTER_RATE_RATIO,
    RATED_CURRENT,
    RATED_SPEED,
    SUPPLY_MARGIN,
    TORQUE_STEP_RATIO,
    VELOCITY_RATIO,
    DefaultGains,
    check_tip_moves,
    composite_gain,
    default_actuators,
    default_damping,
    default_gains,
    gravity_torque_bound,
    joint_inertia_bound,
    mechanical_loop_modes,
    scalar_loop_roots,
    workspace_sample,
)
from rled_control.design.from_arm import scenario_from_arm, start_configuration
from rled_control.design.uncertainty import draw_estimates
from rled_control.errors import InvalidParameterError, StationaryTipError
from rled_control.kinematics import KinematicRegressor
from rled_control.plant.actuators import Actuators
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


def _target(arm: ArmModel) -> np.ndarray:
    """A reachable target 0.3 m or so from the default start (the tip at another q)."""
    offset = np.resize(np.array([0.4, -0.5]), arm.n)
    return arm.position(start_configuration(arm) + offset)


def _gains(arm: ArmModel, actuators: Actuators, sample_rate: float | None = None) -> DefaultGains:
    regressor = KinematicRegressor(arm)
    return default_gains(
        arm,
        regressor=regressor,
        theta_J=regressor.theta_nominal,
        start=start_configuration(arm),
        target=_target(arm),
        inductance=actuators.inductance,
        resistance=actuators.resistance,
        back_emf=actuators.back_emf,
        torque_constant=actuators.torque_constant,
        sample_rate=sample_rate,
    )


def _least_damping(arm: ArmModel, rule: DefaultGains, alpha: float | None = None) -> float:
    """The design model's least damping ratio at the rule's goal (α as given or the rule's)."""
    gains = rule.gains
    q = rule.goal
    g = arm.gravity_torque(q)
    step = 1e-6
    stiffness = np.array([(arm.gravity_torque(q + step * e) - g) / step for e in np.eye(arm.n)]).T
    values = mechanical_loop_modes(
        arm.mass_matrix(q),
        KinematicRegressor(arm).jacobian(q, KinematicRegressor(arm).theta_nominal),
        stiffness,
        alpha=gains.alpha if alpha is None else alpha,
        k_p=gains.k_p,
        K_v=gains.K_v,
        K_I=gains.K_I,
        Lambda=gains.Lambda,
    )
    values = values[np.abs(values) > 1e-7 * np.max(np.abs(values))]
    return float(np.min(-values.real / np.abs(values)))


def test_doubling_every_link_mass_doubles_gains_motors_and_damping(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """K_I, K_v, k_p, K_N, K_E and B scale with the masses; α, Λ, γ and the barrier do not.

    The rules are homogeneous in the inertias: doubling every mass doubles the motors sized
    for them and every torque gain, and leaves the rates (α, Λ) and the task-space threshold.
    """
    arm, heavy = arms
    np.testing.assert_allclose(heavy.mass_matrix(np.ones(2)), 2 * arm.mass_matrix(np.ones(2)))
    motors, heavy_motors = default_actuators(arm), default_actuators(heavy)
    np.testing.assert_allclose(heavy_motors.torque_constant, 2 * motors.torque_constant)
    np.testing.assert_allclose(heavy_motors.back_emf, 2 * motors.back_emf)
    np.testing.assert_allclose(heavy_motors.resistance, motors.resistance)
    np.testing.assert_allclose(default_damping(heavy), 2 * default_damping(arm))
    gains, heavy_gains = _gains(arm, motors), _gains(heavy, heavy_motors)
    for name in ("K_I", "K_v", "k_p"):
        np.testing.assert_allclose(
            getattr(heavy_gains.gains, name), 2 * getattr(gains.gains, name), rtol=1e-6
        )
    for name in ("alpha", "Lambda"):
        np.testing.assert_allclose(
            getattr(heavy_gains.gains, name), getattr(gains.gains, name), rtol=1e-6
        )
    assert heavy_gains.gamma == pytest.approx(gains.gamma, rel=1e-6)
    assert gains.limit_avoidance is not None and heavy_gains.limit_avoidance is not None
    np.testing.assert_allclose(heavy_gains.limit_avoidance.width, gains.limit_avoidance.width)
    np.testing.assert_allclose(
        heavy_gains.limit_avoidance.strength, gains.limit_avoidance.strength, rtol=1e-6
    )


def test_motors_are_sized_rated_and_supplied_by_the_rule(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """K_N I_rated = max(2 G_j, M̄_j q̈_nom, τ_min); u_supply = m (R I_rated + K_E ω_rated)."""
    arm = arms[0]
    motors = default_actuators(arm)
    torque = RATED_CURRENT * motors.torque_constant
    gravity = 2.0 * gravity_torque_bound(arm)
    inertial = NOMINAL_ACCELERATION * joint_inertia_bound(arm)
    np.testing.assert_allclose(torque, np.maximum(np.maximum(gravity, inertial), MINIMUM_TORQUE))
    np.testing.assert_array_equal(motors.rated_current, RATED_CURRENT)
    speed = np.minimum(RATED_SPEED, arm.velocity_limits)
    np.testing.assert_allclose(
        motors.voltage_limit,
        SUPPLY_MARGIN * (motors.resistance * RATED_CURRENT + motors.back_emf * speed),
    )


@pytest.mark.parametrize("case", ["paper", "ur5", "panda"])
def test_alpha_is_the_largest_the_design_model_damps(case: str) -> None:
    """α is the largest value up to the wanted one that the design model damps ≥ ζ_min.

    At α the design model is damped at least ζ_min, and either α is the wanted value or a
    little more would not be.
    The wanted value puts the goal's slowest task direction at OUTER_RATE_RATIO r; the
    design model (:func:`mechanical_loop_modes`) limits it where the diagonal damping of a
    coupled arm would let the outer loop flutter.
    """
    from tests.arms import load_arm

    arm = load_arm(case)
    rule = _gains(arm, default_actuators(arm))
    regressor = KinematicRegressor(arm)
    sigma = np.linalg.svd(regressor.jacobian(rule.goal, regressor.theta_nominal), compute_uv=False)
    wanted = OUTER_RATE_RATIO * INTEGRAL_RATE / sigma[-1] ** 2
    alpha = rule.gains.alpha
    assert alpha <= wanted * (1 + 1e-9)
    assert _least_damping(arm, rule) >= LEAST_DAMPING * (1 - 1e-6)
    if alpha < 0.999 * wanted:
        assert _least_damping(arm, rule, alpha=1.3 * alpha) < LEAST_DAMPING


@pytest.mark.parametrize("case", ["paper", "ur5", "panda"])
def test_velocity_loop_torque_and_reference_speed_bounds(case: str) -> None:
    """D_j ω_ref ≤ 5 K̂_N I_rated; Λ ≥ 8 α σ̄²; the saturated reference ≤ ω_ref at the goal."""
    from tests.arms import load_arm

    arm = load_arm(case)
    motors = default_actuators(arm)
    rule = _gains(arm, motors)
    gains = rule.gains
    damping = gains.K_v / gains.Lambda
    bound = TORQUE_STEP_RATIO * motors.torque_constant * RATED_CURRENT / NOMINAL_JOINT_SPEED
    assert np.all(damping <= bound * (1 + 1e-9))
    assert np.all(gains.Lambda >= FILTER_RATIO * gains.alpha * rule.sigma_max**2 * (1 - 1e-9))
    jacobian = KinematicRegressor(arm).jacobian(rule.goal, KinematicRegressor(arm).theta_nominal)
    s_bar = rule.gamma * 1.5 / 2.0  # linear_saturation's bound, knee 0.5
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * arm.m))).reshape(arm.m, -1).T
    assert gains.alpha * s_bar * np.max(np.linalg.norm(signs @ jacobian, axis=1)) <= (
        NOMINAL_JOINT_SPEED * (1 + 1e-9)
    )
    assert np.all(gains.K_I >= INTEGRAL_RATE * damping * (1 - 1e-9))
    assert VELOCITY_RATIO > 1.0


def test_barrier_rule_widths_and_strengths() -> None:
    """ρ_j = min(0.1 range, 0.5 rad); μ_j = 2 s̄ max Σ_i |Ĵ_ij| (here at the goal and start)."""
    from tests.arms import load_arm

    arm = load_arm("panda")
    rule = _gains(arm, default_actuators(arm))
    barrier = rule.limit_avoidance
    assert barrier is not None
    span = arm.upper_limits - arm.lower_limits
    np.testing.assert_allclose(
        barrier.width, np.minimum(BARRIER_WIDTH_RATIO * span, BARRIER_WIDTH_MAX)
    )  # panda's joints are revolute
    s_bar = rule.gamma * 1.5 / 2.0
    regressor = KinematicRegressor(arm)
    at_goal = np.abs(regressor.jacobian(rule.goal, regressor.theta_nominal)).sum(axis=0)
    assert np.all(barrier.strength >= BARRIER_STRENGTH_RATIO * s_bar * at_goal * (1 - 1e-9))


def test_sampled_data_rates_respect_the_sample_period(arms: tuple[ArmModel, ArmModel]) -> None:
    """At 1 kHz: h (R̂ + K_D)/L̂ ≤ 0.5 and h Λ ≤ 0.5 (forward Euler far from its limit 2)."""
    arm = arms[0]
    motors = default_actuators(arm)
    gains = _gains(arm, motors, sample_rate=1000.0).gains
    h = 1e-3
    assert np.all(h * (motors.resistance + gains.K_D) / motors.inductance <= 0.5 + 1e-9)
    assert np.all(h * gains.Lambda <= CURRENT_STEP_FRACTION + 1e-9)
    continuous = _gains(arm, motors).gains
    assert np.all(gains.K_D <= continuous.K_D)


def test_default_horizon_rule() -> None:
    """The horizon is 2.5 × the predicted settling time, at least 10 s and at most 60 s."""
    from rled_control.design.from_arm import HORIZON_MARGIN, default_horizon

    assert default_horizon(2.0) == 10.0
    assert default_horizon(10.0) == pytest.approx(10.0 * HORIZON_MARGIN)
    assert default_horizon(100.0) == 60.0
    assert default_horizon(float("inf")) == 60.0


@pytest.mark.parametrize("case", ["ur5", "panda", "kinova"])
def test_default_start_is_collision_free_and_away_from_the_limits(case: str) -> None:
    """The default start is collision-free and at least 20 % of each range from the limits.

    No two non-adjacent links collide there, and every joint is outside the barrier's zones.
    """
    from rled_control.arm.collision import SelfCollisionChecker
    from tests.arms import load_arm

    arm = load_arm(case)
    q0 = start_configuration(arm)
    assert SelfCollisionChecker(arm).in_collision(q0) == ()
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    margin = 0.2 * (upper - lower)
    assert np.all(q0 >= lower + margin - 1e-12) and np.all(q0 <= upper - margin + 1e-12)


def test_design_model_is_the_linearisation_of_the_law_on_the_rigid_arm() -> None:
    """mechanical_loop_modes equals a finite-difference linearisation of the law on the arm.

    The law (9)-(11) drives the rigid arm with I = I_d and exact estimates, at rest at the
    target.
    Two computations of one thing: the closed form of the module docstring, and the Jacobian
    of a hand-written right-hand side M q̈ = K_N I_d − g (q, q̇, v, z).
    """
    from tests import spid_setup as paper

    arm = paper.arm()
    controller = paper.controller(None)  # exact estimates
    gains = controller.gains
    regressor = paper.regressor()
    target = paper.TARGET
    q_star = paper.initial_joints()
    q_star = (
        q_star + np.linalg.lstsq(arm.jacobian(q_star), target - arm.position(q_star), rcond=None)[0]
    )
    for _ in range(20):
        q_star = q_star + np.linalg.solve(arm.jacobian(q_star), target - arm.position(q_star))
    n = arm.n
    K_v = np.full(n, float(gains.K_v))
    K_I = np.full(n, float(gains.K_I))
    Lambda = np.full(n, float(gains.Lambda))
    theta = regressor.theta_nominal

    def rhs(x: np.ndarray) -> np.ndarray:
        q, qd, v, z = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        s = np.tanh(arm.position(q) - target)
        jacobian = regressor.jacobian(q, theta)
        torque = -(gains.k_p * jacobian.T @ s + K_v * v + K_I * z)  # K_N I_d, exact K̂_N
        qdd = np.linalg.solve(arm.mass_matrix(q), torque - arm.gravity_torque(q))
        y = qd + gains.alpha * jacobian.T @ s
        return np.concatenate((qd, qdd, -Lambda * v + y, y))

    z_star = -arm.gravity_torque(q_star) / K_I
    x_star = np.concatenate((q_star, np.zeros(2 * n), z_star))
    assert np.max(np.abs(rhs(x_star))) < 1e-9
    step = 1e-6
    numeric = np.array(
        [(rhs(x_star + step * e) - rhs(x_star - step * e)) / (2 * step) for e in np.eye(4 * n)]
    ).T
    g0 = arm.gravity_torque(q_star)
    stiffness = np.array([(arm.gravity_torque(q_star + 1e-7 * e) - g0) / 1e-7 for e in np.eye(n)]).T
    closed = mechanical_loop_modes(
        arm.mass_matrix(q_star),
        regressor.jacobian(q_star, theta),
        stiffness,
        alpha=gains.alpha,
        k_p=gains.k_p,
        K_v=K_v,
        K_I=K_I,
        Lambda=Lambda,
    )
    expected = np.sort_complex(np.linalg.eigvals(numeric))
    np.testing.assert_allclose(np.sort_complex(closed), expected, rtol=1e-4, atol=1e-4)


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
    """Two builds with the same seed write the same YAML; the YAML reads back equal.

    Everything but the planner's note ``reference_path.planning_time`` (a wall time, which
    the law does not read) is the same text.
    """

    def text(scenario: Any) -> str:
        return re.sub(r"planning_time: \S+", "planning_time: T", scenario.to_yaml())

    arm = arms[0]
    target = arm.position(start_configuration(arm)) + np.array([0.2, 0.25])
    target = target.tolist()
    one = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=4)
    two = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=4)
    assert one.controller.reference_path is not None
    assert text(one) == text(two)
    other = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=5)
    assert text(other) != text(one)
    assert type(one).from_yaml_text(one.to_yaml()).to_yaml() == one.to_yaml()


def test_deprecated_scenario_from_arm_warns_and_gives_the_builders_scenario(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """Scenario.from_arm warns (DeprecationWarning naming its new home) and equals the builder.

    The builder is ``rled_control.scenario_from_arm``, the same object as
    ``rled_control.design.from_arm.scenario_from_arm``.
    """
    import rled_control
    from rled_control.scenario import Scenario

    assert rled_control.scenario_from_arm is scenario_from_arm
    arm = arms[0]
    target = arm.position(start_configuration(arm)) + np.array([0.2, 0.25])
    options: dict[str, Any] = {"kinematic_error": 0.2, "actuator_error": 0.3, "seed": 3}
    with pytest.warns(DeprecationWarning, match=r"use rled_control\.scenario_from_arm") as caught:
        deprecated = Scenario.from_arm(arm, target, **options)
    assert [Path(warning.filename).name for warning in caught] == ["test_defaults.py"]
    built = scenario_from_arm(arm, target, **options)
    assert deprecated.controller.reference_path is not None  # the path's keywords pass through
    assert same_but_planning_time(deprecated, built)
    options["path"] = False
    with pytest.warns(DeprecationWarning):
        plain = Scenario.from_arm(arm, target, **options)
    assert plain == scenario_from_arm(arm, target, **options)


def same_but_planning_time(one: Any, two: Any) -> bool:
    """Whether two scenarios are equal but for the planner's wall-time note."""
    first, second = one.model_dump(mode="json"), two.model_dump(mode="json")
    for data in (first, second):
        if data["controller"].get("reference_path") is not None:
            data["controller"]["reference_path"]["planning_time"] = None
    return bool(first == second)


def test_scenario_from_arm_carries_the_rules_gains_estimates_and_bounds(
    arms: tuple[ArmModel, ArmModel],
) -> None:
    """The built scenario's SP-ID section holds exactly what the rules produced.

    Its gains resolve to default_gains' SPIDGains (every field, allow_zero_integral included),
    its estimates and bounds to the drawn ones; its YAML reads back to an equal scenario.
    """
    import dataclasses

    from rled_control.controllers.spid.law import SPIDGains
    from rled_control.design.from_arm import scenario_from_arm
    from rled_control.kinematics import KinematicRegressor
    from rled_control.scenario import Scenario

    arm = arms[0]
    start = start_configuration(arm)
    target = arm.position(start) + np.array([0.2, 0.25])
    scenario = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=6)
    assert Scenario.from_yaml_text(scenario.to_yaml()) == scenario
    regressor = KinematicRegressor(arm)
    motors = default_actuators(arm)
    drawn = draw_estimates(regressor.theta_nominal, motors, 0.2, 0.3, 6)
    rule = default_gains(
        arm,
        regressor=regressor,
        theta_J=drawn.theta_J,
        start=start,
        target=target,
        inductance=drawn.inductance,
        resistance=drawn.resistance,
        back_emf=drawn.back_emf,
        torque_constant=drawn.torque_constant,
    ).gains
    settings = scenario.resolve().controller_settings
    for field in dataclasses.fields(SPIDGains):
        np.testing.assert_array_equal(
            np.broadcast_to(
                getattr(rule, field.name), np.shape(getattr(settings.gains, field.name))
            ),
            getattr(settings.gains, field.name),
            err_msg=field.name,
        )
    np.testing.assert_array_equal(settings.estimates.theta_J, drawn.theta_J)
    np.testing.assert_array_equal(settings.estimates.theta_KE, drawn.back_emf)
    np.testing.assert_array_equal(settings.bounds.theta_J_max, drawn.theta_J_max)


def _one_joint_urdf(tip_xyz: str, joint: str = "revolute") -> str:
    """One joint about (or along) z; the tip frame at ``tip_xyz`` in the moving link."""
    return (
        "<robot name='one'><link name='base'/>"
        "<link name='arm'><inertial><origin xyz='0.1 0 0'/><mass value='1'/><inertia ixx='0.01' "
        "iyy='0.01' izz='0.01' ixy='0' ixz='0' iyz='0'/></inertial></link><link name='tip'/>"
        f"<joint name='j' type='{joint}'><parent link='base'/><child link='arm'/>"
        "<axis xyz='0 0 1'/><limit lower='-2' upper='2' effort='10' velocity='2'/></joint>"
        "<joint name='t' type='fixed'><parent link='arm'/><child link='tip'/>"
        f"<origin xyz='{tip_xyz}'/></joint></robot>"
    )


@pytest.mark.parametrize(
    ("tip_xyz", "joint", "axes"),
    [
        ("0 0 0.3", "revolute", "z"),  # on the axis of rotation
        ("0 0 0.3", "revolute", "x"),
        ("0.2 0 0", "revolute", "z"),  # turns in x-y, the task is z
        ("0.2 0 0", "prismatic", "x"),  # slides along z, the task is x
    ],
)
def test_a_tip_that_does_not_move_along_the_task_axes_is_refused(
    tip_xyz: str, joint: str, axes: str, tmp_path: Path
) -> None:
    """J = 0 on the whole sample: StationaryTipError (a ValueError) from the builder.

    (The gain rules divided by σ_max(J): this was a ZeroDivisionError.) The error names the
    tip and the task axes and carries the largest σ_max(J) it saw (rounding: at most 1e-15).
    """
    path = tmp_path / "one.urdf"
    path.write_text(_one_joint_urdf(tip_xyz, joint))
    arm = ArmModel.from_urdf(path, tip="tip", task_axes=axes)
    target = arm.position(np.array([0.5]))
    with pytest.raises(StationaryTipError) as caught:
        scenario_from_arm(arm, target)
    error = caught.value
    assert isinstance(error, ValueError)
    assert (error.tip, error.task_axes) == ("tip", axes) and error.sigma_max <= 1e-15
    assert f"the tip 'tip' does not move along the task axes '{axes}'" in str(error)
    with pytest.raises(StationaryTipError):
        check_tip_moves(arm, np.array([0.1]))


@pytest.mark.parametrize(("tip_xyz", "axes"), [("0.2 0 0.3", "x"), ("0.3 0.4 0", "y")])
def test_check_tip_moves_is_the_largest_lever_arm_on_the_sample(
    tip_xyz: str, axes: str, tmp_path: Path
) -> None:
    """One revolute joint about z, the tip at (a, b): σ̄ is the hand-written max over the sample.

    x = a cos q − b sin q, y = a sin q + b cos q, so |∂x/∂q| = |a sin q + b cos q| and
    |∂y/∂q| = |a cos q − b sin q|; σ̄ is their largest value on the workspace sample.
    """
    path = tmp_path / "one.urdf"
    path.write_text(_one_joint_urdf(tip_xyz))
    arm = ArmModel.from_urdf(path, tip="tip", task_axes=axes)
    a, b, _ = (float(value) for value in tip_xyz.split())
    q = workspace_sample(arm)[:, 0]
    rate = a * np.sin(q) + b * np.cos(q) if axes == "x" else a * np.cos(q) - b * np.sin(q)
    assert check_tip_moves(arm) == pytest.approx(float(np.max(np.abs(rate))), rel=1e-12)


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
