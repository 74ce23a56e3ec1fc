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


def test_dissipation_terms_use_the_composite_rate_when_gamma_is_positive() -> None:
    """With Γ > 0, T_1's dĴ/dt uses the law's own θ̂̇_J, composite part included.

    The rate is taken from the controller's step at the measurement X = h(q) (an
    independent path from conditions.py's), and T_1 rebuilt from it.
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
        theta_dot = out.state_derivative[sl.theta_J]
        s = law.saturation.s(arm.position(q) - law.target)
        J_hat = regressor.jacobian(q, theta)
        mass, coriolis = arm.mass_matrix(q), arm.coriolis_matrix(q, qd)
        J_hat_dot = regressor.jacobian_dot(q, qd, theta, theta_dot)
        expected = s @ J_hat @ (plant.damping - coriolis.T) @ qd - s @ J_hat_dot @ mass @ qd
        terms = dissipation_terms(
            plant, law, q, qd, theta, np.ones(3), paper.BOUNDS.theta_J_min, paper.BOUNDS.theta_J_max
        )
        assert terms.rest == pytest.approx(float(expected), rel=1e-10, abs=1e-10)
