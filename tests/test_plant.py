"""RLEDPlant: the defining equations (4)-(5), the energy balance, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rled_control.arm.model import ArmModel
from rled_control.errors import InvalidParameterError
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import Measurement, PlantState, RLEDPlant
from tests.arms import load_arm

# The paper's motors (section IV) and damping (A5).
PAPER_ACTUATORS = Actuators(
    inductance=np.array([1.0, 1.0]),
    resistance=np.array([15.0, 15.0]),
    back_emf=np.array([10.0, 8.0]),
    torque_constant=np.array([10.0, 8.0]),
)


def _actuators(arm: ArmModel, equal_constants: bool = True) -> Actuators:
    """Motors for any arm: the paper's for the paper robot, small generic ones otherwise."""
    if arm.n == 2 and equal_constants:
        return PAPER_ACTUATORS
    rng = np.random.default_rng(arm.n)
    torque_constant = rng.uniform(0.8, 1.2, size=arm.n)  # [N·m/A]
    back_emf = torque_constant if equal_constants else rng.uniform(0.5, 1.5, size=arm.n)
    return Actuators(
        inductance=rng.uniform(0.05, 0.15, size=arm.n),  # [H]
        resistance=rng.uniform(1.5, 3.0, size=arm.n),  # [Ω]
        back_emf=back_emf,  # [V·s/rad]
        torque_constant=torque_constant,
    )


def _spd_damping(n: int, seed: int) -> np.ndarray:
    """A random symmetric positive-definite, non-diagonal damping matrix [N·m·s/rad]."""
    a = np.random.default_rng(seed).normal(scale=0.3, size=(n, n))
    return a @ a.T + 0.5 * np.eye(n)


def _random_state(arm: ArmModel, rng: np.random.Generator) -> np.ndarray:
    low = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    high = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    q = rng.uniform(np.maximum(low, -math.pi), np.minimum(high, math.pi))
    return np.concatenate((q, rng.normal(size=arm.n), rng.normal(size=arm.n)))


@pytest.fixture(scope="module")
def paper_plant() -> RLEDPlant:
    return RLEDPlant(load_arm("paper"), PAPER_ACTUATORS, damping=[1.0, 1.0])


@pytest.mark.parametrize("case", ["paper", "ur5", "panda", "kinova"])
@pytest.mark.parametrize("full_damping", [False, True], ids=["diagonal_B", "full_B"])
def test_derivative_satisfies_equations_4_and_5(case: str, full_damping: bool) -> None:
    """The derivative (ABA) satisfies eqs. (4)-(5), checked with CRBA M, Coriolis C and g.

    M q̈ + (B + C) q̇ + g = K_N I, L İ + R I + K_E q̇ = u and d/dt q = q̇ on random states.
    """
    arm = load_arm(case)
    actuators = _actuators(arm, equal_constants=False)
    damping = _spd_damping(arm.n, seed=11) if full_damping else np.linspace(0.5, 1.5, arm.n)
    plant = RLEDPlant(arm, actuators, damping)
    b = damping if full_damping else np.diag(damping)
    rng = np.random.default_rng(2024)
    for _ in range(10):
        state = _random_state(arm, rng)
        u = rng.normal(scale=10.0, size=arm.n)
        q, qd, current = state[: arm.n], state[arm.n : 2 * arm.n], state[2 * arm.n :]
        rate = plant.derivative(0.0, state, u)
        assert rate.shape == (3 * arm.n,)
        np.testing.assert_array_equal(rate[: arm.n], qd)
        qdd, current_rate = rate[arm.n : 2 * arm.n], rate[2 * arm.n :]
        torque = actuators.torque_constant * current
        lhs = (
            arm.mass_matrix(q) @ qdd + (b + arm.coriolis_matrix(q, qd)) @ qd + arm.gravity_torque(q)
        )
        scale = 1.0 + np.max(np.abs(arm.mass_matrix(q))) * np.max(np.abs(qdd))
        np.testing.assert_allclose(lhs, torque, rtol=0, atol=1e-9 * scale)
        voltage = (
            actuators.inductance * current_rate
            + actuators.resistance * current
            + actuators.back_emf * qd
        )
        np.testing.assert_allclose(voltage, u, rtol=1e-12, atol=1e-12)


def _energy_balance(plant: RLEDPlant, horizon: float, seed: int) -> tuple[float, float, float]:
    """Integrate the plant and the supplied power; return (ΔE, ∫Ė dt, ∫ of |power terms|).

    Ė = uᵀI − IᵀRI − q̇ᵀBq̇ + q̇ᵀ(K_N − K_E)I, from Property 3 and g = ∂P/∂q.
    """
    n, act = plant.n, plant.actuators
    rng = np.random.default_rng(seed)
    amplitude = rng.uniform(5.0, 20.0, size=n)  # [V]
    frequency = rng.uniform(1.0, 6.0, size=n)  # [rad/s]
    phase = rng.uniform(0.0, 2 * math.pi, size=n)
    b = plant.damping

    def voltage(t: float) -> np.ndarray:
        return amplitude * np.sin(frequency * t + phase)

    def augmented(t: float, y: np.ndarray) -> np.ndarray:
        x = y[: 3 * n]
        u = voltage(t)
        qd, current = x[n : 2 * n], x[2 * n :]
        supplied = u @ current
        resistive = current @ (act.resistance * current)
        viscous = qd @ b @ qd
        conversion = qd @ ((act.torque_constant - act.back_emf) * current)
        rate = supplied - resistive - viscous + conversion
        total = abs(supplied) + resistive + viscous + abs(conversion)
        return np.concatenate((plant.derivative(t, x, u), [rate, total]))

    state0 = _random_state(plant.arm, rng)
    state0[n : 2 * n] *= 0.5
    solution = solve_ivp(
        augmented,
        (0.0, horizon),
        np.concatenate((state0, [0.0, 0.0])),
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
    )
    assert solution.success, solution.message
    final = solution.y[:, -1]
    change = plant.energy(final[: 3 * n]) - plant.energy(state0)
    return change, float(final[3 * n]), float(final[3 * n + 1])


@pytest.mark.parametrize(
    ("case", "horizon", "full_damping"),
    [
        ("paper", 2.0, False),
        ("paper", 2.0, True),
        ("ur5", 0.5, False),
        ("panda", 0.3, True),
        ("kinova", 0.3, True),
    ],
)
@pytest.mark.parametrize("equal_constants", [True, False], ids=["K_E=K_N", "K_E!=K_N"])
def test_energy_balance(
    case: str, horizon: float, full_damping: bool, equal_constants: bool
) -> None:
    """Energy balance: E(T) − E(0) = ∫ (uᵀI − IᵀRI − q̇ᵀBq̇ + q̇ᵀ(K_N − K_E)I) dt.

    E = kinetic + potential + ½IᵀLI along a simulated stretch under a smooth voltage; with
    K_E = K_N the last term vanishes.
    """
    arm = load_arm(case)
    damping = _spd_damping(arm.n, seed=5) if full_damping else np.full(arm.n, 1.0)
    plant = RLEDPlant(arm, _actuators(arm, equal_constants), damping)
    change, supplied, scale = _energy_balance(plant, horizon, seed=arm.n)
    tolerance = 1e-8 * scale
    assert abs(change - supplied) <= tolerance, (change, supplied, scale)
    assert abs(change) > 1e4 * tolerance  # the stretch really exchanges energy


def test_energy_parts(paper_plant: RLEDPlant) -> None:
    """The energy is kinetic + potential + ½IᵀLI: the magnetic and kinetic parts add separately."""
    arm, plant = paper_plant.arm, paper_plant
    rng = np.random.default_rng(1)
    zero = np.zeros(2)
    for _ in range(10):
        q, qd, current = rng.normal(size=(3, 2))
        at_rest = plant.energy(plant.pack_state(q, zero, zero))
        assert at_rest == pytest.approx(arm.potential_energy(q), abs=1e-12)
        kinetic = 0.5 * qd @ arm.mass_matrix(q) @ qd
        magnetic = 0.5 * current @ (PAPER_ACTUATORS.inductance * current)
        total = plant.energy(plant.pack_state(q, qd, current))
        assert total == pytest.approx(at_rest + kinetic + magnetic, abs=1e-10)


def test_measure_is_task_position_and_copies(paper_plant: RLEDPlant) -> None:
    """measure() gives X = h(q) and copies of q, q̇, I: mutating it cannot change the state."""
    state = paper_plant.pack_state([0.3, 1.1], [0.2, -0.1], [1.0, 2.0])
    kept = state.copy()
    measurement = paper_plant.measure(state)
    assert isinstance(measurement, Measurement)
    assert Measurement._fields == ("X", "q", "qd", "I")
    np.testing.assert_array_equal(measurement.X, paper_plant.arm.position(state[:2]))
    for name, block in zip(("q", "qd", "I"), np.split(state, 3), strict=True):
        np.testing.assert_array_equal(getattr(measurement, name), block)
        getattr(measurement, name)[:] = 123.0
    measurement.X[:] = 123.0
    np.testing.assert_array_equal(state, kept)


def test_pack_and_unpack_round_trip(paper_plant: RLEDPlant) -> None:
    """unpack_state inverts pack_state; the layout is [q, q̇, I] and state_size = 3n."""
    q, qd, current = np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([0.5, 0.6])
    state = paper_plant.pack_state(q, qd, current)
    assert paper_plant.state_size == 6 and paper_plant.n == 2 and paper_plant.m == 2
    np.testing.assert_array_equal(state, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    parts = paper_plant.unpack_state(state)
    assert isinstance(parts, PlantState)
    for got, expected in zip(parts, (q, qd, current), strict=True):
        np.testing.assert_array_equal(got, expected)


def test_shape_errors(paper_plant: RLEDPlant) -> None:
    """Wrongly shaped states, inputs and blocks raise InvalidParameterError naming them."""
    state = np.zeros(6)
    with pytest.raises(InvalidParameterError, match=r"invalid state .*shape \(6,\)"):
        paper_plant.derivative(0.0, np.zeros(5), np.zeros(2))
    with pytest.raises(InvalidParameterError, match=r"invalid u .*shape \(2,\)"):
        paper_plant.derivative(0.0, state, np.zeros(3))
    with pytest.raises(InvalidParameterError, match=r"invalid qd .*shape \(2,\)"):
        paper_plant.pack_state(np.zeros(2), np.zeros(3), np.zeros(2))
    with pytest.raises(InvalidParameterError, match="invalid state"):
        paper_plant.measure(np.zeros((2, 3)))
    with pytest.raises(InvalidParameterError, match="invalid state"):
        paper_plant.energy(np.zeros(7))


@pytest.mark.parametrize(
    ("damping", "fragment"),
    [
        ([1.0, 1.0, 1.0], "shape (2,) (diagonal) or (2, 2)"),
        (np.ones((2, 3)), "shape (2,) (diagonal) or (2, 2)"),
        ([1.0, 0.0], "positive"),
        ([1.0, -1.0], "positive"),
        ([1.0, math.nan], "positive"),
        ([[1.0, 0.5], [0.0, 1.0]], "symmetric"),
        ([[1.0, 2.0], [2.0, 1.0]], "positive definite; its smallest eigenvalue is -1"),
        ([[1.0, math.inf], [math.inf, 1.0]], "finite"),
        ("abc", "positive"),
    ],
)
def test_damping_validation(damping: object, fragment: str) -> None:
    """B must be a positive (n,) diagonal or a symmetric positive-definite (n, n) matrix."""
    with pytest.raises(InvalidParameterError, match="invalid damping") as info:
        RLEDPlant(load_arm("paper"), PAPER_ACTUATORS, damping)
    assert fragment in str(info.value), str(info.value)


def test_damping_forms_agree() -> None:
    """A diagonal B given as a vector or as a matrix gives the same plant derivative."""
    arm = load_arm("paper")
    vector = RLEDPlant(arm, PAPER_ACTUATORS, [1.0, 2.0])
    matrix = RLEDPlant(arm, PAPER_ACTUATORS, np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(vector.damping, matrix.damping)
    state, u = np.array([0.1, 0.2, 0.3, -0.4, 1.0, 2.0]), np.array([3.0, -4.0])
    np.testing.assert_array_equal(vector.derivative(0, state, u), matrix.derivative(0, state, u))
    with pytest.raises(ValueError, match="read-only"):
        vector.damping[0, 0] = 5.0


def test_actuators_must_match_the_arm() -> None:
    """Actuators for a different joint count, or not an Actuators, are rejected with the counts."""
    with pytest.raises(InvalidParameterError, match="has 3 joints but the arm has n = 2"):
        RLEDPlant(load_arm("paper"), Actuators.uniform(3, 1.0, 1.0, 1.0, 1.0), [1.0, 1.0])
    with pytest.raises(
        InvalidParameterError, match="must be an rled_control.plant.actuators.Actuators"
    ):
        RLEDPlant(load_arm("paper"), {"inductance": 1.0}, [1.0, 1.0])  # type: ignore[arg-type]
