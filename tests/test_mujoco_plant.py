"""The MuJoCo plant (issue 21): the same derivatives as the RLED plant, motors handled exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.errors import InvalidParameterError  # noqa: E402
from rled_control.plant.actuators import Actuators  # noqa: E402
from rled_control.plant.mujoco_model import MotorEffects  # noqa: E402
from rled_control.plant.mujoco_plant import MuJoCoPlant  # noqa: E402
from rled_control.plant.rled_plant import RLEDPlant  # noqa: E402
from rled_control.scenario import Scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _paper():
    text = (ROOT / "configs" / "paper_case1.yaml").read_text()
    return Scenario.from_yaml_text(text, base_dir=ROOT / "configs").resolve()


def _worst(arm: ArmModel, actuators: Actuators, damping: np.ndarray, **kwargs):
    """Largest relative q̈ and İ differences over 200 seeded random states."""
    rled = RLEDPlant(arm, actuators, damping)
    mj = MuJoCoPlant(arm, actuators, damping, contacts=False, **kwargs)
    rng = np.random.default_rng(21)
    n = arm.n
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    worst_qdd = worst_current = 0.0
    for _ in range(200):
        state = np.concatenate(
            (rng.uniform(lower, upper), rng.normal(size=n), 2.0 * rng.normal(size=n))
        )
        voltage = 20.0 * rng.normal(size=n)
        a, b = rled.derivative(0.0, state, voltage), mj.derivative(0.0, state, voltage)
        qdd, rate = slice(n, 2 * n), slice(2 * n, 3 * n)
        worst_qdd = max(worst_qdd, np.linalg.norm(a[qdd] - b[qdd]) / np.linalg.norm(a[qdd]))
        worst_current = max(
            worst_current, np.linalg.norm(a[rate] - b[rate]) / np.linalg.norm(a[rate])
        )
    return worst_qdd, worst_current, mj


def test_paper_robot_derivatives_agree_and_effort_limits_are_stripped():
    resolved = _paper()
    qdd, current, plant = _worst(resolved.arm, resolved.actuators, resolved.damping)
    assert qdd <= 1e-6 and current <= 1e-12
    # the URDF's <limit effort="300"> would clip the motor torque: it is switched off, said
    assert plant.built.stripped_effort_limits == {"joint1": 300.0, "joint2": 300.0}
    assert not np.any(plant.model.jnt_actfrclimited)


def test_unequal_torque_and_back_emf_constants_are_exact():
    """K_N != K_E: MuJoCo's single K = sqrt(K_N K_E) with currents scaled by sqrt(K_N/K_E)."""
    resolved = _paper()
    motors = Actuators(
        inductance=resolved.actuators.inductance,
        resistance=resolved.actuators.resistance,
        back_emf=np.array([10.0, 8.0]),
        torque_constant=np.array([7.0, 11.0]),
    )
    qdd, current, _ = _worst(resolved.arm, motors, resolved.damping)
    assert qdd <= 1e-6 and current <= 1e-12


def test_panda_derivatives_agree():
    arm = ArmModel.from_example_robot_data("panda", tip="panda_hand")
    motors = Actuators.uniform(
        7, inductance=0.01, resistance=2.0, back_emf=0.5, torque_constant=0.5
    )
    qdd, current, plant = _worst(arm, motors, np.full(7, 0.5))
    assert qdd <= 1e-6 and current <= 1e-12
    assert plant.model.nv == 7  # the fingers (off the chain to the hand) are removed


def test_full_damping_matrix_refused():
    resolved = _paper()
    with pytest.raises(InvalidParameterError, match="diagonal"):
        MuJoCoPlant(resolved.arm, resolved.actuators, [[1.0, 0.2], [0.2, 1.0]], contacts=False)


def test_armature_through_a_gear_adds_reflected_inertia():
    """Rotor inertia J behind a gear N adds N² J to the joint inertia, and only that."""
    resolved = _paper()
    arm, motors, damping = resolved.arm, resolved.actuators, resolved.damping
    effects = MotorEffects.from_values({"armature": [0.01, 0.02], "gear_ratio": [5.0, 3.0]}, 2)
    plant = MuJoCoPlant(arm, motors, damping, contacts=False, effects=effects)
    state = np.array([0.3, 1.1, 0.4, -0.2, 0.5, -0.3])
    voltage = np.array([4.0, -2.0])
    rled = RLEDPlant(arm, motors, damping).derivative(0.0, state, voltage)
    mj = plant.derivative(0.0, state, voltage)
    q, qd, current = state[:2], state[2:4], state[4:]
    tau = motors.torque_constant * current - damping * qd
    inertia = arm.mass_matrix(q) + np.diag([25 * 0.01, 9 * 0.02])
    bias = arm.coriolis_matrix(q, qd) @ qd + arm.gravity_torque(q)
    expected = np.linalg.solve(inertia, tau - bias)
    np.testing.assert_allclose(mj[2:4], expected, rtol=1e-7)
    assert np.linalg.norm(mj[2:4] - rled[2:4]) > 1e-2 * np.linalg.norm(rled[2:4])
    np.testing.assert_allclose(mj[4:], rled[4:], rtol=1e-12)  # the motors are unchanged
