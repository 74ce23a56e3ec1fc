"""The SP-ID controller (eqs. 9-15, 36-40): structure, identities of the paper, validation.

Most tests evaluate the controller at seeded random states of the paper arm and of a Panda
(n = 7, m = 3) and compare it with an independent computation: its own batch reference form,
finite differences, or the cancellation identities of the paper's Lyapunov analysis computed
from the true plant (which only the test may see).
"""

from __future__ import annotations

import gc
import inspect
import sys
import types
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from rled_control.arm.model import ArmModel
from rled_control.controllers import (
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
)
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.errors import InvalidParameterError
from rled_control.kinematics import KinematicRegressor
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import Measurement, RLEDPlant
from tests import spid_setup as paper
from tests.arms import load_arm


@dataclass(frozen=True)
class Rig:
    """A true plant and a controller with deliberately wrong, non-uniform estimates."""

    arm: ArmModel
    plant: RLEDPlant
    regressor: KinematicRegressor
    gains: SPIDGains
    estimates: SPIDEstimates
    bounds: SPIDBounds
    target: np.ndarray

    def controller(self, adapt: bool = True, **kwargs: Any) -> SPIDController:
        """An SPIDController on this rig's regressor, target, gains, estimates and bounds."""
        return SPIDController(
            self.regressor,
            self.target,
            self.gains,
            self.estimates,
            self.bounds,
            adapt=adapt,
            **kwargs,
        )


@cache
def rig(name: str) -> Rig:
    """'paper': the paper's arm; 'panda': a 7-DOF Panda with made-up motors."""
    arm = load_arm(name)
    regressor = paper.regressor() if name == "paper" else KinematicRegressor(arm)
    n, l = arm.n, regressor.l  # noqa: E741
    ramp_n = np.linspace(1.0, 2.0, n)  # non-uniform gains catch index mix-ups
    if name == "paper":
        actuators = paper.ACTUATORS
        estimates = paper.estimates(1)
        bounds = paper.BOUNDS
        target = paper.TARGET
    else:
        actuators = Actuators(
            inductance=0.5 * ramp_n,
            resistance=2.0 * ramp_n,
            back_emf=3.0 / ramp_n,
            torque_constant=4.0 / ramp_n,
        )
        nominal = regressor.theta_nominal
        spread = 0.3 * np.abs(nominal) + 0.05
        bounds = SPIDBounds(nominal - spread, nominal + spread)
        estimates = SPIDEstimates(
            theta_J=nominal + 0.5 * spread * np.cos(np.arange(l)),
            theta_K=6.0 / ramp_n,
            theta_L=0.8 * ramp_n,
            theta_R=1.5 * ramp_n,
            theta_KE=2.0 / ramp_n,
            theta_KN_prime=5.0 / ramp_n,
        )
        target = arm.position(np.full(n, 0.2))
    plant = RLEDPlant(arm, actuators, np.full(n, 0.7))
    gains = SPIDGains(
        k_p=200.0,
        K_v=1000.0 * ramp_n,
        K_I=260.0 * ramp_n,
        Lambda=12.0 * ramp_n,
        alpha=5.0,
        K_D=300.0 * ramp_n,
        L_1=np.linspace(1.0, 3.0, l),
        L_2=ramp_n,
        L_L=3.0 * ramp_n,
        L_R=2.0 * ramp_n,
        L_E=4.0 * ramp_n,
        L_N=2.5 * ramp_n,
    )
    return Rig(arm, plant, regressor, gains, estimates, bounds, target)


RIGS = ("paper", "panda")


def random_samples(
    r: Rig, controller: SPIDController, count: int, seed: int
) -> Iterator[tuple[np.ndarray, Measurement, np.ndarray]]:
    """Seeded plant states, their measurements and controller states with θ̂ in the interior."""
    rng = np.random.default_rng(seed)
    n = r.arm.n
    for _ in range(count):
        q = rng.uniform(-1.5, 1.5, n)
        qd = rng.uniform(-2.0, 2.0, n)
        current = rng.uniform(-5.0, 5.0, n)
        xp = r.plant.pack_state(q, qd, current)
        measurement = r.plant.measure(xp)
        xc = controller.initial_state()
        blocks = controller.unpack_state(xc)
        blocks.v[:] = rng.normal(size=n) * 0.1
        blocks.z[:] = rng.normal(size=n) * 0.1
        span = r.bounds.theta_J_max - r.bounds.theta_J_min
        blocks.theta_J[:] = r.bounds.theta_J_min + span * rng.uniform(0.1, 0.9, span.size)
        for block in blocks[3:]:
            block *= rng.uniform(0.7, 1.3, n)
        yield xp, measurement, xc


# ------------------------------------------------------------------------- structure


def _reachable(root: object) -> Iterator[object]:
    """Every object reachable from ``root`` through references, modules and classes excluded."""
    module_dicts = {id(vars(m)) for m in list(sys.modules.values()) if hasattr(m, "__dict__")}
    seen: set[int] = set()
    stack = [root]
    while stack:
        obj = stack.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if isinstance(obj, types.ModuleType | type) or id(obj) in module_dicts:
            continue
        yield obj
        stack.extend(gc.get_referents(obj))


FORBIDDEN = (ArmModel, RLEDPlant, Actuators, pin.Model, pin.Data, pin.GeometryModel)


@pytest.mark.parametrize("name", RIGS)
def test_controller_cannot_reach_the_plant_or_the_true_model(name: str) -> None:
    """The controller cannot reach the plant or the true model.

    No ArmModel, RLEDPlant, Actuators or Pinocchio Model/Data is reachable from the
    controller's references (the walker does find a plant planted next to it).
    """
    r = rig(name)
    controller = r.controller()
    reached = list(_reachable(controller))
    assert len(reached) > 50  # the walk went through the regressor and the gains
    found = [type(obj).__name__ for obj in reached if isinstance(obj, FORBIDDEN)]
    assert found == []
    planted = [controller, {"oops": r.plant}]
    assert any(isinstance(obj, RLEDPlant) for obj in _reachable(planted))


def test_constructor_takes_no_plant_or_arm() -> None:
    """The controller is built from the regressor, the target and its own values only."""
    parameters = list(inspect.signature(SPIDController).parameters)
    assert parameters == [
        "regressor",
        "target",
        "gains",
        "initial_estimates",
        "bounds",
        "saturation",
        "adapt",
        "limit_avoidance",
        "torque_adaptation",
        "reference_path",
        "velocity_shaping",
    ]


def test_state_layout_and_initial_state() -> None:
    """state_size = 7n + l; the initial state is [v=0, z=0, θ̂_J, θ̂_K, L̂, R̂, K̂_E, K̂'_N]."""
    r = rig("paper")
    controller = r.controller()
    assert controller.state_size == 7 * 2 + 3
    blocks = controller.unpack_state(controller.initial_state())
    np.testing.assert_array_equal(blocks.v, 0.0)
    np.testing.assert_array_equal(blocks.z, 0.0)
    est = r.estimates
    for got, want in zip(
        blocks[2:],
        (est.theta_J, est.theta_K, est.theta_L, est.theta_R, est.theta_KE, est.theta_KN_prime),
        strict=True,
    ):
        np.testing.assert_array_equal(got, want)
    assert controller.parameter_names == r.regressor.names


# ------------------------------------------------------------- law: two implementations


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("adapt", [True, False])
@pytest.mark.parametrize("torque", ["paper", "complete"])
def test_step_agrees_with_the_batch_reference_form(name: str, adapt: bool, torque: str) -> None:
    """step() agrees with the batch reference form evaluate_many().

    The optimised step and the plainly written evaluate_many give the same outputs,
    including samples with θ̂_J on its bounds and θ̂_K on its floor (projection active),
    for the paper's θ̂_K law (13) and the complete-argument one (13c).
    """
    r = rig(name)
    controller = r.controller(adapt=adapt, torque_adaptation=torque)
    samples = list(random_samples(r, controller, 24, seed=3))
    states = np.array([xc for _, _, xc in samples])
    sl_J = slice(2 * r.arm.n, 2 * r.arm.n + r.regressor.l)
    states[::3, sl_J] = r.bounds.theta_J_max  # on the upper bounds
    states[1::3, sl_J] = r.bounds.theta_J_min  # on the lower bounds
    states[::4, sl_J.stop] = r.bounds.theta_K_min  # θ̂_K,1 on its floor
    measurements = [m for _, m, _ in samples]
    batch = controller.evaluate_many(
        np.array([m.X for m in measurements]),
        np.array([m.q for m in measurements]),
        np.array([m.qd for m in measurements]),
        np.array([m.I for m in measurements]),
        states,
    )
    for i, measurement in enumerate(measurements):
        single = controller.step(measurement, states[i])
        for field in single._fields:
            np.testing.assert_allclose(
                getattr(single, field),
                getattr(batch, field)[i],
                rtol=1e-12,
                atol=1e-9,
                err_msg=field,
            )


def numeric_desired_current_rate(
    controller: SPIDController,
    regressor: Any,
    m: Measurement,
    xc: np.ndarray,
    one_sided: bool = False,
) -> tuple[np.ndarray, np.ndarray, float]:
    """İ_d of ``step`` and its finite-difference value along (Ĵq̇, q̇, ξ̇), and a scale.

    I_d depends on the measurement only through X and q, so the directional derivative of
    I_d(X, q, ξ) along the controller's own estimate of Ẋ and its own state rates is İ_d.
    ``one_sided``: forward, second-order differences (for a θ̂_J on its bound, which a step
    backwards along ξ̇ would carry out of the box).

    Returns:
        (analytic İ_d, numeric İ_d, max(1, max |İ_d|)).
    """
    out = controller.step(m, xc)
    theta_J = controller.unpack_state(xc).theta_J
    X_dot_hat = regressor.jacobian(m.q, theta_J) @ m.qd
    h = 1e-6

    def along(step: float) -> np.ndarray:
        moved = Measurement(m.X + step * X_dot_hat, m.q + step * m.qd, m.qd, m.I)
        return controller.step(moved, xc + step * out.state_derivative).desired_current

    if one_sided:
        numeric = (-3.0 * along(0.0) + 4.0 * along(h) - along(2.0 * h)) / (2.0 * h)
    else:
        numeric = (along(h) - along(-h)) / (2.0 * h)
    scale = max(1.0, float(np.max(np.abs(out.desired_current_rate))))
    return out.desired_current_rate, numeric, scale


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("at_bound", [False, True])
@pytest.mark.parametrize("torque", ["paper", "complete"])
def test_desired_current_rate_is_the_total_derivative_along_believed_dynamics(
    name: str, at_bound: bool, torque: str
) -> None:
    """İ_d is the total derivative of I_d along the controller's believed dynamics.

    İ_d equals the directional derivative of I_d(X, q, ξ) along (Ĵq̇, q̇, ξ̇): the
    controller's own estimate of Ẋ and its own state rates, by central differences.

    I_d depends on the measurement only through X and q, so this is exact in principle
    (with projection active too, at_bound=True, where θ̂̇_J has zeroed components and a
    one-sided difference is used).
    """
    r = rig(name)
    controller = r.controller(torque_adaptation=torque)
    for _, m, xc in random_samples(r, controller, 12, seed=5):
        if at_bound:
            blocks = controller.unpack_state(xc)
            blocks.theta_J[::2] = r.bounds.theta_J_max[::2]
        analytic, numeric, scale = numeric_desired_current_rate(
            controller, r.regressor, m, xc, one_sided=at_bound
        )
        np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * scale)


def test_desired_current_rate_matches_finite_difference_along_a_trajectory() -> None:
    """İ_d matches a finite difference of I_d along a closed-loop trajectory.

    Along a simulated closed-loop trajectory with exact kinematic and actuator estimates
    and adaptation off (so Ĵ = J and ė = Ĵq̇ exactly), İ_d from the controller equals the
    central difference of I_d(t) taken on the dense ODE solution.
    """
    r = rig("paper")
    controller = SPIDController(
        r.regressor,
        paper.TARGET,
        paper.gains(),
        paper.exact_estimates(),
        paper.BOUNDS,
        adapt=False,
    )
    plant = paper.plant()
    split = plant.state_size

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        out = controller.step(plant.measure(x[:split]), x[split:])
        return np.concatenate((plant.derivative(t, x[:split], out.voltage), out.state_derivative))

    x0 = np.concatenate(
        (
            plant.pack_state(paper.initial_joints(), np.zeros(2), np.zeros(2)),
            controller.initial_state(),
        )
    )
    solution = solve_ivp(
        rhs, (0.0, 0.4), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True
    )
    assert solution.success

    def outputs(t: float) -> Any:
        x = solution.sol(t)
        return controller.step(plant.measure(x[:split]), x[split:])

    h = 1e-5
    worst = 0.0
    for t in np.linspace(0.02, 0.38, 19):
        numeric = (outputs(t + h).desired_current - outputs(t - h).desired_current) / (2 * h)
        analytic = outputs(t).desired_current_rate
        worst = max(
            worst,
            float(np.max(np.abs(analytic - numeric)) / max(1.0, float(np.max(np.abs(analytic))))),
        )
    assert worst < 1e-5


# ------------------------------------------------------ identities of the Lyapunov proof


@pytest.mark.parametrize("name", RIGS)
def test_kinematic_adaptation_cancels_the_jacobian_error_term(name: str) -> None:
    """The kinematic adaptation (12) cancels the Jacobian-error term (27).

    Eqs. (12), (27): k_p Δθ_Jᵀ L₁⁻¹ θ̂̇_J = k_p s(e)ᵀ (J − Ĵ) q̇ with the TRUE Jacobian,
    so the adaptation removes the kinematic-uncertainty term of W₁ (θ̂_J inside its box).
    """
    r = rig(name)
    controller = r.controller()
    theta_true = r.regressor.theta_nominal
    sl = slice(2 * r.arm.n, 2 * r.arm.n + r.regressor.l)
    for _, m, xc in random_samples(r, controller, 10, seed=7):
        out = controller.step(m, xc)
        theta_hat = xc[sl]
        rate = out.state_derivative[sl]
        s = controller.saturation.s(out.error)
        lhs = r.gains.k_p * (theta_true - theta_hat) @ (rate / r.gains.L_1)
        J_hat = r.regressor.jacobian(m.q, theta_hat)
        rhs = r.gains.k_p * s @ ((r.arm.jacobian(m.q) - J_hat) @ m.qd)
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("name", RIGS)
def test_torque_constant_adaptation_cancels_the_transmission_error_term(name: str) -> None:
    """The K̂_N adaptation (13) cancels the transmission-error term (28).

    Eqs. (13), (28): k_p Δθ_Kᵀ K̂_N⁻¹ L₂⁻¹ θ̂̇_K = k_p q̇ᵀ (I − K_N K̂_N⁻¹) Ĵᵀ s(e)
    with the TRUE K_N (θ̂_K above its floor).
    """
    r = rig(name)
    controller = r.controller()
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    K_N = r.plant.actuators.torque_constant
    for _, m, xc in random_samples(r, controller, 10, seed=11):
        out = controller.step(m, xc)
        blocks = controller.unpack_state(xc)
        rate = out.state_derivative[2 * n + l : 3 * n + l]
        s = controller.saturation.s(out.error)
        J_hat = r.regressor.jacobian(m.q, blocks.theta_J)
        lhs = r.gains.k_p * (K_N - blocks.theta_K) @ (rate / blocks.theta_K / r.gains.L_2)
        rhs = r.gains.k_p * m.qd @ ((1.0 - K_N / blocks.theta_K) * (J_hat.T @ s))
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("name", RIGS)
def test_actuator_laws_make_the_actuator_lyapunov_terms_dissipative(name: str) -> None:
    """The actuator laws (37)-(40) give the Lyapunov derivative (45).

    Eqs. (42)-(45): with the true plant's dI/dt and the controller's İ_d,

    d/dt [½ĨᵀLĨ + Σ ½(θ − θ̂)ᵀ L_x⁻¹ (θ − θ̂)] = −Ĩᵀ(R + K_D)Ĩ − yᵀ K_N Ĩ

    (the −yᵀK_NĨ cancels the coupling term of V̇₁, leaving (45)).
    """
    r = rig(name)
    controller = r.controller()
    n = r.arm.n
    act = r.plant.actuators
    truth = (act.inductance, act.resistance, act.back_emf, act.torque_constant)
    gains = (r.gains.L_L, r.gains.L_R, r.gains.L_E, r.gains.L_N)
    for xp, m, xc in random_samples(r, controller, 10, seed=13):
        out = controller.step(m, xc)
        I_tilde = m.I - out.desired_current
        I_tilde_dot = r.plant.derivative(0.0, xp, out.voltage)[2 * n :] - out.desired_current_rate
        blocks = controller.unpack_state(xc)
        estimates = blocks[4:]
        rates = controller.unpack_state(out.state_derivative)[4:]
        V_dot = I_tilde @ (act.inductance * I_tilde_dot)
        for true, estimate, rate, gain in zip(truth, estimates, rates, gains, strict=True):
            V_dot -= (true - estimate) @ (rate / gain)
        expected = -I_tilde @ ((act.resistance + r.gains.K_D) * I_tilde) - out.y @ (
            act.torque_constant * I_tilde
        )
        assert V_dot == pytest.approx(expected, rel=1e-9, abs=1e-6)


def test_current_error_obeys_eq_42() -> None:
    """The closed-loop current error obeys eq. (42).

    Eq. (42): L Ĩ̇ + (R + K_D) Ĩ = diag(İ_d)(θ̂_L − θ_L) + diag(I_d)(θ̂_R − θ_R)
    + diag(q̇)(θ̂_KE − θ_KE) − diag(y) θ̂_K'N, with the plant's true motors.
    """
    r = rig("paper")
    controller = r.controller()
    act = r.plant.actuators
    for xp, m, xc in random_samples(r, controller, 10, seed=17):
        out = controller.step(m, xc)
        b = controller.unpack_state(xc)
        I_tilde = m.I - out.desired_current
        I_tilde_dot = r.plant.derivative(0.0, xp, out.voltage)[4:] - out.desired_current_rate
        lhs = act.inductance * I_tilde_dot + (act.resistance + r.gains.K_D) * I_tilde
        rhs = (
            out.desired_current_rate * (b.theta_L - act.inductance)
            + out.desired_current * (b.theta_R - act.resistance)
            + m.qd * (b.theta_KE - act.back_emf)
            - out.y * b.theta_KN_prime
        )
        np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-8)


def test_filter_and_integrator_follow_eqs_10_and_11() -> None:
    """v̇ = −Λv + q̇ + αĴᵀs(e), ż = y = q̇ + αĴᵀs(e), I_d = −K̂_N⁻¹(Ĵᵀk_p s + K_v v + K_I z)."""
    r = rig("paper")
    controller = r.controller()
    for _, m, xc in random_samples(r, controller, 5, seed=19):
        out = controller.step(m, xc)
        b = controller.unpack_state(xc)
        JTs = r.regressor.jacobian(m.q, b.theta_J).T @ np.tanh(m.X - r.target)
        y = m.qd + r.gains.alpha * JTs
        np.testing.assert_allclose(out.y, y, rtol=1e-12)
        derivative = controller.unpack_state(out.state_derivative)
        np.testing.assert_allclose(derivative.v, -r.gains.Lambda * b.v + y, rtol=1e-12)
        np.testing.assert_allclose(derivative.z, y, rtol=1e-12)
        w = r.gains.k_p * JTs + r.gains.K_v * b.v + r.gains.K_I * b.z
        np.testing.assert_allclose(out.desired_current, -w / b.theta_K, rtol=1e-12)
        np.testing.assert_allclose(out.error, m.X - r.target, rtol=0, atol=0)


# ------------------------------------------------------------ projection, adapt, advance


def test_adapt_false_freezes_every_estimate() -> None:
    """adapt=False: all adaptation rates are exactly zero; v and z still evolve."""
    r = rig("paper")
    controller = r.controller(adapt=False)
    for _, m, xc in random_samples(r, controller, 5, seed=23):
        d = controller.unpack_state(controller.step(m, xc).state_derivative)
        for block in d[2:]:
            np.testing.assert_array_equal(block, 0.0)
        assert np.any(d.z != 0.0)


def test_projection_blocks_outward_rates_inside_the_controller() -> None:
    """The projections act inside the controller.

    With θ̂_J on its bounds and θ̂_K on its floor, the state derivative has no outward
    component (eqs. 14, 15) but keeps the inward ones.
    """
    r = rig("paper")
    controller = r.controller()
    n, l = 2, 3  # noqa: E741
    sl_J = slice(2 * n, 2 * n + l)
    sl_K = slice(2 * n + l, 3 * n + l)
    blocked = 0
    for _, m, xc in random_samples(r, controller, 40, seed=29):
        free = controller.step(m, xc).state_derivative
        for bound in (r.bounds.theta_J_max, r.bounds.theta_J_min):
            x = xc.copy()
            x[sl_J] = bound
            x[sl_K] = r.bounds.theta_K_min
            rate = controller.step(m, x).state_derivative
            outward_J = np.sign(bound - 0.5 * (r.bounds.theta_J_max + r.bounds.theta_J_min))
            assert np.all(rate[sl_J] * outward_J <= 0.0)
            assert np.all(rate[sl_K] >= 0.0)
            blocked += int(np.count_nonzero(rate[sl_J] == 0.0))
        assert free.shape == (controller.state_size,)
    assert blocked > 10  # the outward case did occur


def test_advance_is_forward_euler_with_discrete_projection() -> None:
    """advance(ξ, ξ̇, dt) = ξ + dt ξ̇, then θ̂_J clipped into its box and θ̂_K to its floor."""
    r = rig("paper")
    controller = r.controller()
    xc = controller.initial_state()
    rate = np.linspace(-3.0, 3.0, xc.size)
    new = controller.advance(xc, rate, 1e-3)
    np.testing.assert_allclose(new, xc + 1e-3 * rate)
    far = controller.advance(xc, np.full(xc.size, -1e4), 1.0)
    blocks = controller.unpack_state(far)
    np.testing.assert_array_equal(blocks.theta_J, r.bounds.theta_J_min)
    np.testing.assert_array_equal(blocks.theta_K, r.bounds.theta_K_min)


def test_other_saturation_function_bounds_the_proportional_action() -> None:
    """With LinearSaturation(γ), a huge error gives a bounded Ĵᵀ k_p s(e) (s saturates)."""
    r = rig("paper")
    sat = LinearSaturation(gamma=0.05)
    controller = r.controller(saturation=sat)
    xp, m, xc = next(random_samples(r, controller, 1, seed=31))
    far = Measurement(m.X + 100.0, m.q, m.qd, m.I)
    blocks = controller.unpack_state(xc)
    out = controller.step(far, xc)
    w = -out.desired_current * blocks.theta_K - r.gains.K_v * blocks.v - r.gains.K_I * blocks.z
    J_hat = r.regressor.jacobian(m.q, blocks.theta_J)
    np.testing.assert_allclose(w, r.gains.k_p * J_hat.T @ np.full(2, sat.bound), rtol=1e-12)


# ------------------------------------------------------------------------ validation


def _controller(**changes: Any) -> SPIDController:
    r = rig("paper")
    values: dict[str, Any] = {
        "regressor": r.regressor,
        "target": r.target,
        "gains": r.gains,
        "initial_estimates": r.estimates,
        "bounds": r.bounds,
    }
    values.update(changes)
    return SPIDController(**values)


def _gains(**changes: Any) -> SPIDGains:
    values: dict[str, Any] = dict(paper.GAINS)
    values.update(changes)
    return SPIDGains(**values)


def _estimates(**changes: Any) -> SPIDEstimates:
    values: dict[str, Any] = {
        "theta_J": [0.5, 0.6, 0.1],
        "theta_K": [15.0, 12.0],
        "theta_L": 2.5,
        "theta_R": [10.0, 12.0],
        "theta_KE": [15.0, 10.0],
        "theta_KN_prime": [15.0, 12.0],
    }
    values.update(changes)
    return SPIDEstimates(**values)


INVALID = {
    "k_p negative": (lambda: _gains(k_p=-200.0), "invalid k_p"),
    "alpha zero": (lambda: _gains(alpha=0.0), "invalid alpha"),
    "alpha vector": (lambda: _gains(alpha=[5.0, 5.0]), "invalid alpha.*scalar"),
    "K_v negative entry": (lambda: _gains(K_v=[1000.0, -1.0]), "invalid K_v.*positive"),
    "K_v full matrix": (lambda: _gains(K_v=[[1.0, 2.0], [3.0, 4.0]]), "K_v.*diagonal"),
    "K_D nan": (lambda: _gains(K_D=float("nan")), "invalid K_D.*finite"),
    "K_D inf": (lambda: _gains(K_D=[300.0, float("inf")]), "invalid K_D.*finite"),
    "K_I zero": (lambda: _gains(K_I=0.0), "invalid K_I.*positive"),
    "K_I negative with flag": (
        lambda: _gains(K_I=-1.0, allow_zero_integral=True),
        "invalid K_I.*>= 0",
    ),
    "L_N string": (lambda: _gains(L_N="three"), "invalid L_N"),
    "K_v wrong length": (
        lambda: _controller(gains=_gains(K_v=[1.0, 2.0, 3.0])),
        "invalid K_v.*2 entries",
    ),
    "L_1 wrong length": (
        lambda: _controller(gains=_gains(L_1=[1.0, 1.0])),
        "invalid L_1.*3 entries.*tip_joint",
    ),
    "theta_K zero": (lambda: _estimates(theta_K=[0.0, 12.0]), "invalid theta_K.*positive"),
    "R negative": (lambda: _estimates(theta_R=[-10.0, 12.0]), "invalid theta_R.*positive"),
    "theta_J nan": (lambda: _estimates(theta_J=[0.5, float("nan"), 0.1]), "invalid theta_J"),
    "theta_J outside bounds": (
        lambda: _controller(initial_estimates=_estimates(theta_J=[0.5, 0.6, 0.7])),
        "invalid theta_J.*outside.*tip_joint.y",
    ),
    "theta_J wrong length": (
        lambda: _controller(initial_estimates=_estimates(theta_J=[0.5, 0.6])),
        "invalid theta_J.*3 entries",
    ),
    "theta_K below floor": (
        lambda: _controller(bounds=SPIDBounds([0.1, 0.1, -0.5], [1, 1.2, 0.5], 20.0)),
        "invalid theta_K.*theta_K_min",
    ),
    "bounds reversed": (lambda: SPIDBounds([0.1, 2.0, -0.5], [1.0, 1.2, 0.5]), "lower bound"),
    "bounds lengths": (lambda: SPIDBounds([0.1, 0.1], [1.0, 1.2, 0.5]), "same length"),
    "floor not positive": (lambda: SPIDBounds([0.1], [1.0], theta_K_min=0.0), "theta_K_min"),
    "bounds wrong length": (
        lambda: _controller(bounds=SPIDBounds([0.1, 0.1], [1.0, 1.2])),
        "3 entries",
    ),
    "target wrong shape": (lambda: _controller(target=[0.5, 0.5, 0.0]), "invalid target"),
    "target nan": (lambda: _controller(target=[0.5, float("nan")]), "invalid target"),
    "gains not SPIDGains": (lambda: _controller(gains=paper.GAINS), "invalid gains"),
}


@pytest.mark.parametrize("case", list(INVALID), ids=list(INVALID))
def test_invalid_gains_estimates_and_bounds_are_rejected_with_their_name(case: str) -> None:
    """Each invalid value raises InvalidParameterError (a ValueError) naming the value."""
    build, message = INVALID[case]
    with pytest.raises(InvalidParameterError, match=message) as info:
        build()
    assert isinstance(info.value, ValueError)


def test_zero_integral_gain_is_allowed_only_with_the_flag() -> None:
    """K_I = 0 is accepted only with allow_zero_integral=True; z then has no effect on I_d."""
    controller = _controller(gains=_gains(K_I=0.0, allow_zero_integral=True))
    r = rig("paper")
    _, m, xc = next(random_samples(r, controller, 1, seed=37))
    shifted = xc.copy()
    shifted[2:4] += 5.0  # z
    np.testing.assert_allclose(
        controller.step(m, xc).desired_current, controller.step(m, shifted).desired_current
    )


def test_step_rejects_a_state_of_the_wrong_shape() -> None:
    """A controller state of the wrong length is an InvalidParameterError naming 'state'."""
    controller = _controller()
    _, m, _ = next(random_samples(rig("paper"), controller, 1, seed=41))
    with pytest.raises(InvalidParameterError, match="invalid state"):
        controller.step(m, np.zeros(controller.state_size + 1))
