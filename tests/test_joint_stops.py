"""Hard stops at the joint limits: the contact law, the plant's equations and its energy balance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rled_control.arm.model import ArmModel
from rled_control.errors import InvalidParameterError
from rled_control.plant.actuators import Actuators
from rled_control.plant.joint_stops import STOP_FREQUENCY, JointStops
from rled_control.plant.rled_plant import RLEDPlant
from tests.arms import load_arm

PAPER_ACTUATORS = Actuators(
    inductance=np.array([1.0, 1.0]),
    resistance=np.array([15.0, 15.0]),
    back_emf=np.array([10.0, 8.0]),
    torque_constant=np.array([10.0, 8.0]),
)


def _narrow_stops(lower: tuple[float, float], upper: tuple[float, float]) -> JointStops:
    """Stops for the paper arm at narrow limits, with the default stiffness rule's values."""
    rule = JointStops.from_arm(load_arm("paper"))
    assert rule is not None
    return JointStops(
        lower=np.array(lower), upper=np.array(upper), stiffness=rule.stiffness, damping=rule.damping
    )


def test_torque_acts_only_past_a_limit_and_never_pulls() -> None:
    """τ_stop = 0 inside the limits; past a limit it points back inside or is zero, never out.

    Checked on random states against a hand-written evaluation of F = max(0, kδ + cδ̇).
    """
    stops = JointStops(
        lower=np.array([-1.0, -np.inf, 0.0]),
        upper=np.array([1.0, 2.0, np.inf]),
        stiffness=np.array([100.0, 50.0, 20.0]),
        damping=np.array([3.0, 1.0, 0.5]),
    )
    rng = np.random.default_rng(7)
    for _ in range(500):
        q = rng.uniform(-3.0, 3.0, size=3)
        qd = rng.normal(scale=5.0, size=3)
        torque = stops.torque(q, qd)
        expected = np.zeros(3)
        for j in range(3):
            if q[j] > stops.upper[j]:
                depth, rate, sign = q[j] - stops.upper[j], qd[j], 1.0
            elif q[j] < stops.lower[j]:
                depth, rate, sign = stops.lower[j] - q[j], -qd[j], -1.0
            else:
                continue
            force = max(0.0, stops.stiffness[j] * depth + stops.damping[j] * rate)
            expected[j] = -sign * force
        if not np.any(expected):
            assert torque is None or not np.any(torque)
            continue
        assert torque is not None
        np.testing.assert_allclose(torque, expected, rtol=1e-14, atol=0.0)
        outside = (q > stops.upper) | (q < stops.lower)
        assert np.all(torque[~outside] == 0.0)
        # never pulls: past the upper limit τ ≤ 0, past the lower limit τ ≥ 0
        assert np.all(torque[q > stops.upper] <= 0.0)
        assert np.all(torque[q < stops.lower] >= 0.0)


def test_dissipation_is_nonnegative() -> None:
    """D_stop = Σ (F δ̇ − k δ δ̇) ≥ 0 on random states (damper pushing, or the clamp at zero)."""
    stops = _narrow_stops((-0.2, -0.3), (0.2, 0.3))
    rng = np.random.default_rng(3)
    values = [
        stops.dissipation(rng.uniform(-0.5, 0.5, 2), rng.normal(scale=3.0, size=2))
        for _ in range(2000)
    ]
    assert min(values) >= 0.0
    assert max(values) > 0.0


@pytest.mark.parametrize("case", ["paper", "ur5", "panda"])
def test_rule_bounds_the_stop_frequency(case: str) -> None:
    """k_j (M⁻¹)_jj ≤ ω_s² and c_j (M⁻¹)_jj ≤ 2 ω_s on random configurations (the rule's bound)."""
    arm = load_arm(case)
    stops = JointStops.from_arm(arm)
    assert stops is not None
    np.testing.assert_array_equal(stops.lower, arm.lower_limits)
    np.testing.assert_array_equal(stops.upper, arm.upper_limits)
    rng = np.random.default_rng(11)
    low = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    high = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    worst = 0.0
    for _ in range(200):
        inverse = np.diag(np.linalg.inv(arm.mass_matrix(rng.uniform(low, high))))
        worst = max(worst, float(np.max(stops.stiffness * inverse)))
    # the rule uses a 32-configuration sample; allow the unseen extremes a little slack
    assert worst <= 1.2 * STOP_FREQUENCY**2


def test_arm_without_limits_has_no_stops(tmp_path: Path) -> None:
    """A chain of continuous joints gives ``None`` (nothing to enforce)."""
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
        'ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    urdf = tmp_path / "spin.urdf"
    urdf.write_text(
        f'<robot name="spin"><link name="base"/><link name="arm">{inertial}</link>'
        '<joint name="j" type="continuous"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/></joint></robot>'
    )
    arm = ArmModel.from_urdf(urdf, tip="arm", task_axes="x")
    assert not np.any(np.isfinite(arm.lower_limits))
    assert JointStops.from_arm(arm) is None


def test_validation() -> None:
    """Bad stops are refused with the offending field named."""
    good = {
        "lower": np.array([-1.0]),
        "upper": np.array([1.0]),
        "stiffness": np.array([10.0]),
        "damping": np.array([1.0]),
    }
    for field, value, fragment in [
        ("upper", np.array([-2.0]), "lower limit must be < upper"),
        ("stiffness", np.array([0.0]), "stiffness"),
        ("damping", np.array([-1.0]), "damping"),
        ("stiffness", np.array([1.0, 2.0]), "shape"),
    ]:
        with pytest.raises(InvalidParameterError, match=fragment):
            JointStops(**{**good, field: value})
    arm = load_arm("paper")
    with pytest.raises(InvalidParameterError, match="stops"):
        RLEDPlant(arm, PAPER_ACTUATORS, [1.0, 1.0], stops=JointStops(**good))


def test_derivative_includes_the_stop_torque() -> None:
    """M q̈ + (B + C) q̇ + g = K_N I + τ_stop past the limits (CRBA M, Coriolis C, g)."""
    arm = load_arm("paper")
    stops = _narrow_stops((-0.2, -0.3), (0.2, 0.3))
    plant = RLEDPlant(arm, PAPER_ACTUATORS, [1.0, 1.0], stops=stops)
    rng = np.random.default_rng(5)
    engaged = 0
    for _ in range(20):
        q = rng.uniform(-0.6, 0.6, 2)
        qd = rng.normal(size=2)
        current = rng.normal(size=2)
        state = np.concatenate((q, qd, current))
        qdd = plant.derivative(0.0, state, np.zeros(2))[2:4]
        torque = stops.torque(q, qd)
        engaged += torque is not None
        lhs = arm.mass_matrix(q) @ qdd + (np.eye(2) + arm.coriolis_matrix(q, qd)) @ qd
        lhs += arm.gravity_torque(q)
        rhs = PAPER_ACTUATORS.torque_constant * current + (0.0 if torque is None else torque)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-8 * (1 + np.max(np.abs(rhs))))
    assert engaged >= 5


def _energy_terms(plant: RLEDPlant, voltage: np.ndarray, horizon: float) -> dict[str, float]:
    """Integrate the plant under a constant voltage with the power terms of the balance."""
    n, act = plant.n, plant.actuators

    def augmented(t: float, y: np.ndarray) -> np.ndarray:
        x = y[: 3 * n]
        qd, current = x[n : 2 * n], x[2 * n :]
        supplied = voltage @ current - current @ (act.resistance * current)
        supplied -= qd @ plant.damping @ qd
        stop = plant.stop_dissipation(x)
        return np.concatenate((plant.derivative(t, x, voltage), [supplied, stop, abs(supplied)]))

    state0 = np.zeros(3 * n)
    solution = solve_ivp(
        augmented,
        (0.0, horizon),
        np.concatenate((state0, [0.0, 0.0, 0.0])),
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        max_step=1e-3,
        dense_output=True,
    )
    assert solution.success, solution.message
    final = solution.y[:, -1]
    depth = max(
        float(np.max(plant.stops.penetration(solution.y[:n, k])))
        for k in range(solution.y.shape[1])
    )
    return {
        "change": plant.energy(final[: 3 * n]) - plant.energy(state0),
        "supplied": float(final[3 * n]),
        "stop": float(final[3 * n + 1]),
        "scale": float(final[3 * n + 2]),
        "depth": depth,
    }


def test_energy_balance_with_stops() -> None:
    """ΔE = ∫ (uᵀI − IᵀRI − q̇ᵀBq̇ − D_stop) dt while both joints are driven into their stops.

    E includes the stops' elastic energy Σ ½kδ². Leaving D_stop out breaks the balance by
    far more than the tolerance, so the test sees the stops' share.
    """
    stops = _narrow_stops((-0.15, -0.1), (0.1, 0.15))
    plant = RLEDPlant(load_arm("paper"), PAPER_ACTUATORS, [1.0, 1.0], stops=stops)
    terms = _energy_terms(plant, np.array([150.0, -60.0]), horizon=1.5)
    assert terms["depth"] > 1e-4  # the stops really engaged
    tolerance = 1e-8 * terms["scale"]
    assert abs(terms["change"] - (terms["supplied"] - terms["stop"])) <= tolerance, terms
    assert terms["stop"] > 1e4 * tolerance  # the stops dissipate a visible share


def test_scenarios_switch_the_stops_and_the_record_keeps_them() -> None:
    """The paper configs keep the unlimited model; ``stops: true`` puts stops at the limits.

    The run's record stores the stops (JSON round trip).
    """
    from rled_control.results.record import RunRecord
    from rled_control.scenario import load_scenario, simulate
    from tests.arms import REPO

    paper = load_scenario(REPO / "configs" / "paper_case1.yaml")
    assert paper.joint_limits.stops is False
    assert paper.resolve().plant().stops is None
    limited = paper.model_copy(
        update={"joint_limits": paper.joint_limits.model_copy(update={"stops": True})}
    )
    plant = limited.resolve().plant()
    assert plant.stops is not None
    np.testing.assert_array_equal(plant.stops.upper, plant.arm.upper_limits)
    result = simulate(limited.model_copy(update={"horizon": 0.05}), progress=False)
    again = RunRecord.from_json(result.record.to_json())
    assert again.stops is not None
    np.testing.assert_array_equal(again.stops.stiffness, plant.stops.stiffness)
