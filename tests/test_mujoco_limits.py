"""The MuJoCo plant's joint limits: MuJoCo limit constraints at the URDF's limits when asked."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.plant.actuators import Actuators  # noqa: E402
from rled_control.plant.mujoco_plant import MuJoCoPlant  # noqa: E402


def _driven_to(limits: bool, voltage: float) -> tuple[ArmModel, np.ndarray]:
    """A UR5 driven 1 s at a constant voltage on every joint from the middle of its ranges."""
    arm = ArmModel.from_example_robot_data("ur5", tip="tool0")
    n = arm.n
    actuators = Actuators.uniform(n, 0.01, 1.0, 1.0, 1.0)
    plant = MuJoCoPlant(arm, actuators, np.full(n, 0.5), limits=limits, contacts=False)
    lower, upper = np.asarray(arm.lower_limits), np.asarray(arm.upper_limits)
    state = np.concatenate((0.5 * (lower + upper), np.zeros(n), np.zeros(n)))
    plant.begin(state)
    u = np.full(n, voltage)
    t = 0.0
    for _ in range(100):
        state = plant.advance(t, state, u, 0.01)
        t += 0.01
    return arm, state[:n]


def test_limits_hold_each_joint_inside_its_range_when_asked() -> None:
    """Driven hard past their ranges, joints stop at the URDF limits with limits on, not off.

    Without limits the same push carries at least one joint beyond its upper limit (so the
    push is real); with them every joint stays within 1 mrad of its range (MuJoCo's limits are
    soft constraints; at MuJoCo's default stiffness the wrist gave way by 74 mrad here, at the
    plant's, which is the contacts', by 0.04 mrad).
    """
    arm, free = _driven_to(False, 60.0)
    upper = np.asarray(arm.upper_limits)
    assert np.any(free > upper + 0.1), (free, upper)
    arm, held = _driven_to(True, 60.0)
    lower = np.asarray(arm.lower_limits)
    assert np.all(held <= upper + 1e-3) and np.all(held >= lower - 1e-3), (held, upper)
