"""Projection operators Φ₁ (eq. 14) and Φ₂ (eq. 15)."""

from __future__ import annotations

import numpy as np

from rled_control.controllers.parts.projection import project_kinematic, project_positive

LOWER = np.array([0.1, 0.1, -0.5])
UPPER = np.array([1.0, 1.2, 0.5])


def test_kinematic_projection_passes_interior_rates_through() -> None:
    """Φ₁ r = r whenever θ̂ is strictly inside [θ_min, θ_max], whatever the sign of r."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        theta = rng.uniform(LOWER, UPPER)
        rate = rng.normal(size=3) * 10.0
        np.testing.assert_array_equal(project_kinematic(theta, rate, LOWER, UPPER), rate)


def test_kinematic_projection_blocks_only_outward_rates_on_the_boundary() -> None:
    """On a bound, the outward component is zeroed, the inward one passes (eq. 14 cases)."""
    theta = np.array([1.0, 0.1, 0.0])  # at upper of 0, at lower of 1, interior 2
    out = project_kinematic(theta, np.array([2.0, -3.0, 4.0]), LOWER, UPPER)
    np.testing.assert_array_equal(out, [0.0, 0.0, 4.0])
    back = project_kinematic(theta, np.array([-2.0, 3.0, -4.0]), LOWER, UPPER)
    np.testing.assert_array_equal(back, [-2.0, 3.0, -4.0])


def test_kinematic_projection_keeps_parameter_in_bounds_under_adversarial_rate() -> None:
    """Φ₁ keeps θ̂_J in its box under an adversarial rate.

    An adversarial rate (always pushing each component towards its nearer bound, with
    large random magnitudes and occasional reversals) integrated by forward Euler through Φ₁
    never leaves the box by more than one Euler step, and reaches both bounds (so the test
    exercises the blocking cases).
    """
    rng = np.random.default_rng(2)
    theta = np.array([0.5, 0.6, 0.0])
    dt = 1e-3
    largest = 500.0
    reached_upper = np.zeros(3, dtype=bool)
    reached_lower = np.zeros(3, dtype=bool)
    for k in range(20000):
        towards = np.where(theta - LOWER < UPPER - theta, -1.0, 1.0)
        if k % 5000 >= 4000:
            towards = -towards  # reverse for a while, so the other bound is met too
        rate = towards * rng.uniform(50.0, largest, 3)
        theta = theta + dt * project_kinematic(theta, rate, LOWER, UPPER)
        assert np.all(theta >= LOWER - dt * largest)
        assert np.all(theta <= UPPER + dt * largest)
        reached_upper |= theta >= UPPER
        reached_lower |= theta <= LOWER
    assert reached_upper.all() and reached_lower.all()
    # beyond a bound, an outward rate cannot move the estimate further out
    beyond = np.array([1.05, 0.05, 0.6])
    np.testing.assert_array_equal(
        project_kinematic(beyond, np.array([1.0, -1.0, 1.0]), LOWER, UPPER), 0.0
    )


def test_positive_projection_keeps_theta_K_above_its_floor() -> None:
    """Φ₂ keeps θ̂_K above its floor.

    Φ₂: rates pass above the floor; at/below it only increasing rates pass, so a
    decreasing rate integrated by Euler cannot take θ̂_K below floor − one step.
    """
    floor = 1e-3
    np.testing.assert_array_equal(
        project_positive(np.array([5.0, 0.5]), np.array([-3.0, 2.0]), floor), [-3.0, 2.0]
    )
    np.testing.assert_array_equal(
        project_positive(np.array([floor, 0.0]), np.array([-3.0, 2.0]), floor), [0.0, 2.0]
    )
    theta = np.array([2.0, 0.01])
    dt = 1e-3
    rate = 0.5  # one Euler step (5e-4) is smaller than the floor: θ̂_K stays > 0
    for _ in range(10000):
        theta = theta + dt * project_positive(theta, np.array([-rate, -rate]), floor)
        assert np.all(theta >= floor - dt * rate)
    assert np.all(theta > 0.0)
    assert np.all(theta < floor + dt * rate)


def test_projections_do_not_modify_inputs() -> None:
    """Φ returns a new array; θ̂ and the raw rate are untouched."""
    theta = np.array([1.0, 0.1, 0.0])
    rate = np.array([2.0, -3.0, 4.0])
    project_kinematic(theta, rate, LOWER, UPPER)
    project_positive(theta, rate, 0.5)
    np.testing.assert_array_equal(rate, [2.0, -3.0, 4.0])
    np.testing.assert_array_equal(theta, [1.0, 0.1, 0.0])
