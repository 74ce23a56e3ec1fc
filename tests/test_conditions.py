"""The sampled estimates of the paper's constants: each against an independent computation.

ĉ against the saturation's own bound 1/(2 sup s'); λ_m's vertex maximum against interior
draws of the box (convexity); k_0 against explicit counterexamples under gravity and against
the inequality (24) on fresh samples without gravity; the terms of (25) against finite
differences of M, Ĵ and s along the motion.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rled_control.analysis.conditions import (
    dissipation_terms,
    saturation_constant,
    sufficient_conditions,
)
from rled_control.arm.model import ArmModel
from rled_control.controllers import SPIDBounds, SPIDController
from rled_control.controllers.parts.saturation import LinearSaturation, Tanh
from rled_control.plant.rled_plant import RLEDPlant
from tests import spid_setup as paper

#: Joint 2's range of the gravity-free arm, away from the straight (singular) arm [rad].
ELBOW = (0.6, 2.4)


@cache
def gravity_free_plant(folder: Path) -> RLEDPlant:
    """The paper's arm without gravity, joint 2 in ELBOW: Ĵ g = 0 and Ĵ regular, k_0 > 0."""
    text = Path(paper.arm().urdf_path).read_text()
    limit = (
        '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="300" velocity="10"/>'
    )
    elbow = f'<limit lower="{ELBOW[0]}" upper="{ELBOW[1]}" effort="300" velocity="10"/>'
    head, tail = text.rsplit(limit, 1)  # joint 2's limit is the last one
    path = folder / "elbow.urdf"
    path.write_text(head + elbow + tail)
    flat = ArmModel.from_urdf(path, tip="tip", task_axes="xy", gravity=(0.0, 0.0, 0.0))
    return RLEDPlant(flat, paper.ACTUATORS, paper.DAMPING)


@pytest.mark.parametrize("function", [Tanh(), LinearSaturation(gamma=0.2, knee=0.5)])
def test_c_hat_is_the_saturations_constant(function: object) -> None:
    """Inf S/s² on the grid is 1/(2 sup s') = 1/2 for both functions (16), reached as e → 0."""
    assert saturation_constant(function) == pytest.approx(function.c, abs=1e-6)  # type: ignore[arg-type, attr-defined]


def test_lambda_m_at_the_vertices_bounds_the_interior() -> None:
    """λ_max[Ĵ M Ĵᵀ] at 2000 interior θ̂_J never exceeds the sampled λ_m (max over vertices)."""
    plant = paper.plant()
    law = paper.controller(1).desired_current_law
    found = sufficient_conditions(plant, law, samples=16, seed=4)
    rng = np.random.default_rng(4)
    lower, upper = paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
    configurations = rng.uniform(-np.pi, np.pi, size=(16, 2))  # the same draws as inside
    largest = 0.0
    for q in configurations:
        mass = plant.arm.mass_matrix(q)
        for theta in rng.uniform(lower, upper, size=(125, 3)):
            J_hat = law.regressor.jacobian(q, theta)
            largest = max(largest, float(np.linalg.eigvalsh(J_hat @ mass @ J_hat.T)[-1]))
    assert largest <= found.constants.lambda_m * (1 + 1e-12)
    assert found.sample.all_vertices and found.sample.vertices == 8


def test_k_0_under_gravity_is_minus_infinity_and_here_is_why() -> None:
    """Along s = −ε Ĵg the left side of (24) is negative for small ε: no k_0 > 0 exists."""
    plant = paper.plant()
    controller = paper.controller(1)
    found = sufficient_conditions(plant, controller.desired_current_law, samples=8)
    assert found.constants.k_0 == -np.inf
    assert not found.conditions[2].holds and found.conditions[2].margin == -np.inf
    q = paper.initial_joints()
    J_hat = controller.regressor.jacobian(q, paper.estimates(1).theta_J)
    pull = J_hat @ plant.arm.gravity_torque(q)
    ratio = plant.actuators.torque_constant / paper.estimates(1).theta_K
    s = -1e-6 * pull
    left = 200.0 * s @ J_hat @ (ratio[:, None] * J_hat.T) @ s + s @ pull
    assert left < 0.0


def test_k_0_without_gravity_is_the_infimum_of_24_on_fresh_samples(tmp_path: Path) -> None:
    """Without gravity k_0 is the sampled infimum of (24)'s ratio.

    On 400 fresh (q, θ̂_J, s) draws the ratio stays above 0.9 k_0 and comes within 25 % of it
    (the estimate is neither too large nor too cautious). θ̂_J's box is kept small (±2 cm)
    and the elbow away from straight, so that Ĵ stays regular and k_0 is well above 0.
    """
    plant = gravity_free_plant(tmp_path)
    theta = paper.estimates(1).theta_J
    bounds = SPIDBounds(theta - 0.02, theta + 0.02)
    controller = SPIDController(
        paper.regressor(), paper.TARGET, paper.gains(), paper.estimates(1), bounds
    )
    found = sufficient_conditions(plant, controller.desired_current_law, samples=512)
    k_0, k_p = found.constants.k_0, 200.0
    assert np.isfinite(k_0) and k_0 > 0.0
    assert "vanishing" in found.constants.k_0_reason
    rng = np.random.default_rng(11)
    ratio = plant.actuators.torque_constant / paper.estimates(1).theta_K
    fresh = []
    for _ in range(400):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(*ELBOW)])
        J_hat = controller.regressor.jacobian(q, rng.uniform(theta - 0.02, theta + 0.02))
        quadratic = J_hat @ (ratio[:, None] * J_hat.T)
        for s in rng.normal(size=(20, 2)):
            fresh.append(k_p * s @ quadratic @ s / ((k_p + 1.0) * (s @ s)))
    assert min(fresh) >= 0.9 * k_0
    assert min(fresh) <= 1.25 * k_0


def test_dissipation_terms_match_finite_differences() -> None:
    """T_0 and T_1 of (25) with Ṁ, dĴ/dt and ṡ by central differences along (q̇, θ̂̇_J)."""
    plant = paper.plant()
    law = paper.controller(1).desired_current_law
    arm, regressor = plant.arm, law.regressor
    rng = np.random.default_rng(2)
    L_1 = np.ones(3)
    lower, upper = paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
    h = 1e-6
    for _ in range(5):
        q, qd = rng.uniform(-2.0, 2.0, 2), rng.uniform(-3.0, 3.0, 2)
        theta = rng.uniform(lower + 0.05, upper - 0.05)
        terms = dissipation_terms(plant, law, q, qd, theta, L_1, lower, upper)
        e = arm.position(q) - law.target
        s = np.tanh(e)
        theta_dot = L_1 * (regressor.Y(q, qd).T @ s)  # (12), interior
        M_dot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
        J_dot = (
            regressor.jacobian(q + h * qd, theta + h * theta_dot)
            - regressor.jacobian(q - h * qd, theta - h * theta_dot)
        ) / (2 * h)
        s_dot = (
            np.tanh(arm.position(q + h * qd) - law.target)
            - np.tanh(arm.position(q - h * qd) - law.target)
        ) / (2 * h)
        J_hat, mass = regressor.jacobian(q, theta), arm.mass_matrix(q)
        C = arm.coriolis_matrix(q, qd)
        rest = s @ J_hat @ (plant.damping - M_dot + C) @ qd - s @ J_dot @ mass @ qd
        np.testing.assert_allclose(terms.quadratic, -s_dot @ J_hat @ mass @ qd, rtol=1e-6)
        np.testing.assert_allclose(terms.rest, rest, rtol=1e-6, atol=1e-8)


def test_margins_follow_the_gains() -> None:
    """A huge k_p and a tiny α make (20) hold (positive margin); the paper's gains fail it."""
    plant = paper.plant()
    paper_law = paper.controller(1).desired_current_law
    failed = sufficient_conditions(plant, paper_law, samples=16).conditions[0]
    assert failed.margin < 0.0 and not failed.holds
    stiff = paper.controller(1, k_p=1e6, alpha=0.01).desired_current_law
    held = sufficient_conditions(plant, stiff, samples=16).conditions[0]
    assert held.margin > 0.0 and held.holds


def test_the_speed_bound_is_stated_and_can_be_given() -> None:
    """Without a bound the URDF's velocity limits are used (and said); a given one is used."""
    law = paper.controller(1).desired_current_law
    default = sufficient_conditions(paper.plant(), law, samples=8)
    assert default.sample.speed_bound == (10.0, 10.0)
    assert default.sample.speed_source == "URDF velocity limits"
    given = sufficient_conditions(paper.plant(), law, samples=8, speed_bound=[1.0, 2.0])
    assert given.sample.speed_bound == (1.0, 2.0) and given.sample.speed_source == "given"


def test_dissipation_terms_split_the_composite_rate_when_gamma_is_positive() -> None:
    """With Γ > 0, T_1 uses law (12)'s θ̂̇_J and T_1 + T_Γ the law's own (composite) θ̂̇_J.

    The law's rate is taken from the controller's step at the measurement X = h(q) (an
    independent path from conditions.py's), and both sums rebuilt from it.
    """
    plant = paper.plant()
    controller = paper.controller(1, Gamma=15.6)
    law = controller.desired_current_law
    assert law.composite
    rng = np.random.default_rng(11)
    regressor, arm = controller.regressor, plant.arm
    sl = law.slices
    for _ in range(6):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3.0, 3.0, 2)
        theta = rng.uniform(paper.BOUNDS.theta_J_min + 0.05, paper.BOUNDS.theta_J_max - 0.05)
        state = controller.initial_state().copy()
        state[sl.theta_J] = theta
        out = controller.step(plant.measure(plant.pack_state(q, qd, np.zeros(2))), state)
        own_rate = out.state_derivative[sl.theta_J]
        s = law.saturation.s(arm.position(q) - law.target)
        paper_rate = regressor.Y(q, qd).T @ s  # (12), L_1 = 1, interior
        J_hat = regressor.jacobian(q, theta)
        mass, coriolis = arm.mass_matrix(q), arm.coriolis_matrix(q, qd)

        base = s @ J_hat @ (plant.damping - coriolis.T) @ qd
        t_1 = {
            name: float(base - s @ regressor.jacobian_dot(q, qd, theta, rate) @ mass @ qd)
            for name, rate in (("paper", paper_rate), ("own", own_rate))
        }
        terms = dissipation_terms(
            plant, law, q, qd, theta, np.ones(3), paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
        )
        assert terms.rest == pytest.approx(t_1["paper"], rel=1e-10, abs=1e-10)
        assert terms.rest + terms.composite == pytest.approx(t_1["own"], rel=1e-10, abs=1e-10)
        assert abs(terms.composite) > 1e-6  # the composite part is there


def _composite_gain_by_hand(plant: RLEDPlant, law: object, q: np.ndarray) -> float:
    """‖Γ^½ Y_h L₁ B_s‖₂ with Y_h and ∂Ĵ/∂θ_k by central differences in θ.

    (Not the kernels' Y_h and jacobian_dot that composite_cross_gain uses.)
    """
    regressor, arm = law.regressor, plant.arm  # type: ignore[attr-defined]
    gains = law.gains()  # type: ignore[attr-defined]
    theta = law.initial_head[law.slices.theta_J]  # type: ignore[attr-defined]
    s = law.saturation.s(arm.position(q) - law.target)  # type: ignore[attr-defined]
    mass, h = arm.mass_matrix(q), 1e-6
    Y_h = np.empty((regressor.m, regressor.l))
    rows = np.empty((regressor.l, arm.n))
    for k in range(regressor.l):
        step = np.zeros(regressor.l)
        step[k] = h
        Y_h[:, k] = (regressor.position(q, theta + step) - regressor.position(q, theta - step)) / (
            2 * h
        )
        dJ = (regressor.jacobian(q, theta + step) - regressor.jacobian(q, theta - step)) / (2 * h)
        rows[k] = s @ dJ @ mass
    N = np.diag(np.sqrt(gains.Gamma)) @ Y_h @ np.diag(gains.L_1) @ rows
    return float(np.linalg.svd(N, compute_uv=False)[0])


def test_33c_constant_and_margin_by_hand() -> None:
    """c_Γ and (33c)'s margin recomputed by hand, and c_Γ bounds T_Γ at random states.

    At each of the sample's configurations ‖Γ^½ Y_h L₁ B_s‖ by finite differences in θ equals
    composite_cross_gain; c_Γ is their maximum; (33c)'s margin is 4 k_p (λ_min[B] − α c_0) −
    α² c_Γ² with law (12)'s c_0; at 200 random (θ̂_J, q̇) at those q, |T_Γ| ≤ c_Γ(q) ‖q̇‖ ‖Γ^½ε‖
    and the ratio comes within 10 % of c_Γ(q) (the bound is the supremum, not loose).
    """
    plant = paper.plant()
    gamma = np.array([15.6, 4.0])
    law = paper.controller(1, Gamma=gamma).desired_current_law
    found = sufficient_conditions(plant, law, samples=8, seed=3)
    assert found.values is not None and found.values.composite_gains is not None
    by_hand = [_composite_gain_by_hand(plant, law, q) for q in found.values.configurations]
    np.testing.assert_allclose(found.values.composite_gains, by_hand, rtol=1e-6)
    c_Gamma = max(by_hand)
    assert found.constants.c_Gamma == pytest.approx(c_Gamma, rel=1e-6)
    # c_0 is law (12)'s: the same as with Γ = 0 on the same draws
    plain = sufficient_conditions(plant, paper.controller(1).desired_current_law, samples=8, seed=3)
    assert found.constants.c_0 == plain.constants.c_0
    margin = next(c.margin for c in found.conditions if c.equation == "33c")
    expected = 4 * 200.0 * (1.0 - 5.0 * found.constants.c_0) - 25.0 * c_Gamma**2
    assert margin == pytest.approx(expected, rel=1e-6)
    rng = np.random.default_rng(5)
    lower, upper = paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
    for q, bound in zip(found.values.configurations[:3], by_hand[:3], strict=True):
        ratios = []
        for _ in range(200):
            theta, qd = rng.uniform(lower + 0.01, upper - 0.01), rng.uniform(-10.0, 10.0, 2)
            terms = dissipation_terms(plant, law, q, qd, theta, np.ones(3), lower, upper)
            epsilon = law.regressor.position(q, theta) - plant.arm.position(q)
            scale = np.linalg.norm(qd) * np.linalg.norm(np.sqrt(gamma) * epsilon)
            ratios.append(abs(terms.composite) / scale)
        assert max(ratios) <= bound * (1 + 1e-9)
        assert max(ratios) >= 0.9 * bound


def test_33c_is_absent_at_gamma_zero() -> None:
    """Γ = 0: no (33c), c_Γ = 0, T_Γ = 0 (the paper's law has no composite part)."""
    plant = paper.plant()
    law = paper.controller(1).desired_current_law
    assert not law.composite
    found = sufficient_conditions(plant, law, samples=8)
    assert [c.equation for c in found.conditions] == ["20", "33", "34"]
    assert found.constants.c_Gamma == 0.0
    assert found.values is not None and found.values.composite_gains is None
    lower, upper = paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
    terms = dissipation_terms(
        plant,
        law,
        np.array([0.3, 1.2]),
        np.array([2.0, -1.0]),
        paper.estimates(1).theta_J,
        np.ones(3),
        lower,
        upper,
    )
    assert terms.composite == 0.0
