"""Inverse kinematics on the true model: h(q) = X within the joint limits."""

from __future__ import annotations

import numpy as np
import pytest

from rled_control.arm.ik import inverse_kinematics

from .arms import load_arm


@pytest.mark.parametrize("case", ["paper", "ur5", "panda", "kinova"])
def test_solution_reaches_forward_kinematics_of_a_random_configuration(case: str) -> None:
    """For X = h(q*) with q* random, the solution q satisfies h(q) = X inside the limits."""
    arm = load_arm(case)
    rng = np.random.default_rng(7)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    for _ in range(3):
        target = arm.position(rng.uniform(lower, upper))
        solution = inverse_kinematics(arm, target)
        assert solution.converged
        np.testing.assert_allclose(arm.position(solution.q), target, atol=1e-9)
        assert np.all(solution.q >= arm.lower_limits) and np.all(solution.q <= arm.upper_limits)


def test_branch_constraint_selects_the_elbow() -> None:
    """The paper's X0 has an elbow-up and an elbow-down solution; the branch picks one."""
    arm = load_arm("paper")
    up = inverse_kinematics(arm, [0.8, 0.32], branches=[(1, 1)])
    down = inverse_kinematics(arm, [0.8, 0.32], branches=[(1, -1)])
    assert up.converged and down.converged
    assert up.q[1] > 0 > down.q[1]
    np.testing.assert_allclose(arm.position(up.q), arm.position(down.q), atol=1e-9)


def test_unreachable_position_is_not_converged() -> None:
    """A point beyond the reach is unconverged; its residual is the distance to the reach."""
    arm = load_arm("paper")
    reach = max(np.linalg.norm(arm.position([0.0, q2])) for q2 in np.linspace(-np.pi, np.pi, 4001))
    solution = inverse_kinematics(arm, [2.0, 0.0], attempts=4)
    assert not solution.converged
    assert solution.residual == pytest.approx(2.0 - reach, abs=1e-5)
