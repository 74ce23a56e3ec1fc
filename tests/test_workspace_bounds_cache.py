"""An arm's workspace bounds, computed once per process (rled_control.design.workspace).

:func:`~rled_control.design.workspace.arm_bounds` reads only the arm (its content) and the seed;
a sweep builds a fresh arm from the same URDF for every run. The cached bounds must be the
computed ones to the bit, be served to a fresh arm of the same content without sampling again,
not be served to another content or seed, and not be changed by a caller's edits.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.design import workspace

ARMS = {"ur5": "tool0", "panda": "panda_hand_tcp"}


def fresh(name: str, tip: str | None = None) -> ArmModel:
    """A new arm object of the example robot ``name``."""
    return ArmModel.from_example_robot_data(name, tip=tip or ARMS[name])


def same(first: workspace.ArmBounds, second: workspace.ArmBounds) -> bool:
    """Whether two bounds are equal to the bit."""
    return (
        np.array_equal(first.inertia, second.inertia)
        and np.array_equal(first.gravity, second.gravity)
        and np.array_equal(first.gravity_stiffness, second.gravity_stiffness)
        and first.sigma_max == second.sigma_max
        and first.lambda_m == second.lambda_m
    )


def counting_mass_matrix(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count ArmModel.mass_matrix calls (the sample's work) from here on."""
    calls = [0]
    original = ArmModel.mass_matrix

    def mass_matrix(self: ArmModel, q: Any) -> np.ndarray:
        calls[0] += 1
        return original(self, q)

    monkeypatch.setattr(ArmModel, "mass_matrix", mass_matrix)
    return calls


@pytest.mark.parametrize("name", sorted(ARMS))
@pytest.mark.parametrize("seed", [0, 3])
def test_a_fresh_arm_of_the_same_content_gets_the_computed_bounds_without_sampling(
    name: str, seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The second arm object's bounds come without a mass matrix, equal to a fresh computation."""
    first = workspace.arm_bounds(fresh(name), seed)
    calls = counting_mass_matrix(monkeypatch)
    second = workspace.arm_bounds(fresh(name), seed)
    assert calls[0] == 0
    monkeypatch.undo()
    assert same(first, second)
    assert same(second, workspace._sampled_bounds(fresh(name), seed))


def test_another_content_or_seed_is_computed_and_edits_do_not_reach_the_cache(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Another tip (content) or seed samples again; a caller's edit stays its own."""
    arm = fresh("ur5")
    bounds = workspace.arm_bounds(arm, 0)
    kept = bounds.inertia.copy()
    bounds.inertia[:] = -1.0
    bounds.gravity[:] = -1.0
    assert np.array_equal(workspace.arm_bounds(fresh("ur5"), 0).inertia, kept)
    calls = counting_mass_matrix(monkeypatch)
    other_tip = workspace.arm_bounds(fresh("ur5", "wrist_3_link"), 0)
    assert calls[0] == workspace.SAMPLE_COUNT
    workspace.arm_bounds(fresh("ur5"), 1)
    assert calls[0] == 2 * workspace.SAMPLE_COUNT
    monkeypatch.undo()
    assert same(other_tip, workspace._sampled_bounds(fresh("ur5", "wrist_3_link"), 0))
