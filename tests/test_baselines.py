"""The baselines' laws on seeded random states against hand-written evaluations of their equations.

``adaptive_jacobian_cascade`` (eqs. 9-15 then the PI loop), ``approximate_jacobian`` (9-11
with frozen estimates, then the PI loop) and the oracle ``ta_pd`` (Takegaki & Arimoto with
the exact model, then the PI loop) are evaluated on the paper's arm and on a Panda (n = 7,
m = 3) and compared with the equations written out below in plain NumPy; the oracle's J and
g are computed independently of the law (J from the symbolic regressor at the true θ_J, g by
central differences of the potential energy). The reference walk shows that only the oracle
reaches the true model.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cache

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.controllers import (
    AdaptiveJacobianCascade,
    ApproximateJacobianController,
    DesiredCurrentGains,
    PICurrentLoop,
    SPIDController,
    TakegakiArimotoGains,
    TakegakiArimotoPD,
)
from rled_control.controllers.parts.current_loop import CurrentLoopCascade
from rled_control.controllers.parts.saturation import Tanh
from rled_control.errors import InvalidParameterError
from rled_control.measurement import Measurement
from tests.test_spid import FORBIDDEN, RIGS, Rig, _reachable, rig

SEEDS = (0, 1, 2)


def step_one_gains(r: Rig) -> DesiredCurrentGains:
    """The rig's SP-ID step-1 gains as DesiredCurrentGains."""
    g = r.gains
    return DesiredCurrentGains(
        k_p=g.k_p, K_v=g.K_v, K_I=g.K_I, Lambda=g.Lambda, alpha=g.alpha, L_1=g.L_1, L_2=g.L_2
    )


@cache
def current_loop(name: str) -> PICurrentLoop:
    """A PI loop with non-uniform gains (catches index mix-ups)."""
    n = rig(name).arm.n
    ramp = np.linspace(1.0, 2.0, n)
    return PICurrentLoop(proportional=300.0 * ramp, integral=900.0 / ramp, back_emf=4.0 * ramp)


def cascade(name: str, adapt: bool = True) -> AdaptiveJacobianCascade:
    """The adaptive cascade (or the approximate one) on a rig."""
    r = rig(name)
    if not adapt:
        return ApproximateJacobianController(
            r.regressor,
            r.target,
            step_one_gains(r),
            r.estimates.theta_J,
            r.estimates.theta_K,
            current_loop(name),
        )
    return AdaptiveJacobianCascade(
        r.regressor,
        r.target,
        step_one_gains(r),
        r.estimates.theta_J,
        r.estimates.theta_K,
        r.bounds,
        current_loop(name),
    )


def oracle(name: str, saturated: bool = True) -> TakegakiArimotoPD:
    """The oracle on a rig, K_p per task axis and K_d per joint non-uniform."""
    r = rig(name)
    m, n = r.arm.m, r.arm.n
    gains = TakegakiArimotoGains(K_p=np.linspace(500.0, 900.0, m), K_d=np.linspace(40.0, 90.0, n))
    return TakegakiArimotoPD(
        r.plant, r.target, gains, current_loop(name), saturation=Tanh() if saturated else None
    )


def samples(
    r: Rig, controller: CurrentLoopCascade, seed: int, count: int = 4
) -> Iterator[tuple[Measurement, np.ndarray]]:
    """Seeded measurements and controller states (θ̂_J strictly inside its bounds)."""
    rng = np.random.default_rng(seed)
    n = r.arm.n
    for _ in range(count):
        q = rng.uniform(-1.5, 1.5, n)
        xp = r.plant.pack_state(q, rng.uniform(-2.0, 2.0, n), rng.uniform(-5.0, 5.0, n))
        state = controller.initial_state() + rng.normal(size=controller.state_size) * 0.1
        if isinstance(controller, AdaptiveJacobianCascade):
            blocks = controller.unpack_state(state)
            span = r.bounds.theta_J_max - r.bounds.theta_J_min
            blocks.theta_J[:] = r.bounds.theta_J_min + span * rng.uniform(0.1, 0.9, span.size)
            blocks.theta_K[:] = np.abs(blocks.theta_K) * rng.uniform(0.7, 1.3, n) + 0.5
        yield r.plant.measure(xp), state


def hand_written_cascade(
    r: Rig, loop: PICurrentLoop, measurement: Measurement, state: np.ndarray, adapt: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, I_d, state derivative) of eqs. (9)-(13) and the PI loop, written out."""
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    g = r.gains
    v, z = state[:n], state[n : 2 * n]
    theta_J, theta_K = state[2 * n : 2 * n + l], state[2 * n + l : 3 * n + l]
    xi = state[3 * n + l :]
    q, qd, current = measurement.q, measurement.qd, measurement.I
    s = np.tanh(measurement.X - r.target)  # s(e), tanh
    J_hat = r.regressor.jacobian(q, theta_J)
    y = qd + g.alpha * J_hat.T @ s  # (11)
    v_dot = -g.Lambda * v + y  # (10)
    I_d = -(g.k_p * J_hat.T @ s + g.K_v * v + g.K_I * z) / theta_K  # (9)
    if adapt:
        theta_J_dot = g.L_1 * (r.regressor.Y(q, qd).T @ s)  # (12), interior
        theta_K_dot = -g.L_2 * qd * (J_hat.T @ s)  # (13)
    else:
        theta_J_dot, theta_K_dot = np.zeros(l), np.zeros(n)
    u = loop.proportional * (I_d - current) + loop.integral * xi + loop.back_emf * qd
    derivative = np.concatenate((v_dot, y, theta_J_dot, theta_K_dot, I_d - current))
    return u, I_d, derivative


def true_jacobian_and_gravity(
    arm: ArmModel, r: Rig, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """J(q) from the symbolic regressor at the true θ_J; g(q) = ∂P/∂q by central differences."""
    jacobian = r.regressor.jacobian(q, r.regressor.theta_nominal)
    step = 1e-6
    gravity = np.array(
        [
            (arm.potential_energy(q + step * e) - arm.potential_energy(q - step * e)) / (2 * step)
            for e in np.eye(arm.n)
        ]
    )
    return jacobian, gravity


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("adapt", [True, False])
@pytest.mark.parametrize("seed", SEEDS)
def test_cascades_evaluate_step_one_and_the_pi_loop(name: str, adapt: bool, seed: int) -> None:
    """u, I_d and every state rate of both cascades equal eqs. (9)-(13) + the PI loop by hand."""
    r = rig(name)
    controller = cascade(name, adapt)
    for measurement, state in samples(r, controller, seed):
        out = controller.step(measurement, state)
        u, I_d, derivative = hand_written_cascade(r, current_loop(name), measurement, state, adapt)
        np.testing.assert_allclose(out.desired_current, I_d, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.voltage, u, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(out.state_derivative, derivative, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.error, measurement.X - r.target, atol=0.0)


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("saturated", [True, False])
@pytest.mark.parametrize("seed", SEEDS)
def test_oracle_is_takegaki_arimoto_with_the_exact_model(
    name: str, saturated: bool, seed: int
) -> None:
    """τ_d = −Jᵀ K_p s(e) − K_d q̇ + g(q), I_d = K_N⁻¹ τ_d and the PI loop, J and g independent."""
    r = rig(name)
    controller = oracle(name, saturated)
    K_p = np.linspace(500.0, 900.0, r.arm.m)
    K_d = np.linspace(40.0, 90.0, r.arm.n)
    loop = current_loop(name)
    for measurement, state in samples(r, controller, seed):
        error = measurement.X - r.target
        pulled = np.tanh(error) if saturated else error
        jacobian, gravity = true_jacobian_and_gravity(r.arm, r, measurement.q)
        torque = -jacobian.T @ (K_p * pulled) - K_d * measurement.qd + gravity
        I_d = torque / r.plant.actuators.torque_constant
        u = (
            loop.proportional * (I_d - measurement.I)
            + loop.integral * state
            + loop.back_emf * measurement.qd
        )
        out = controller.step(measurement, state)
        np.testing.assert_allclose(out.desired_current, I_d, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(out.voltage, u, rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(out.state_derivative, out.desired_current - measurement.I)


@pytest.mark.parametrize("name", RIGS)
@pytest.mark.parametrize("which", ["adaptive", "approximate", "oracle"])
def test_step_agrees_with_the_batch_form(name: str, which: str) -> None:
    """evaluate_many (used to record a continuous run) gives step's outputs on every sample."""
    r = rig(name)
    controller = {"adaptive": cascade(name), "approximate": cascade(name, False)}.get(which)
    controller = controller if controller is not None else oracle(name)
    pairs = list(samples(r, controller, seed=7, count=5))
    X = np.array([m.X for m, _ in pairs])
    q = np.array([m.q for m, _ in pairs])
    qd = np.array([m.qd for m, _ in pairs])
    current = np.array([m.I for m, _ in pairs])
    states = np.array([s for _, s in pairs])
    batch = controller.evaluate_many(X, q, qd, current, states)
    for k, (measurement, state) in enumerate(pairs):
        out = controller.step(measurement, state)
        for field in ("voltage", "state_derivative", "desired_current", "error"):
            np.testing.assert_allclose(
                getattr(batch, field)[k], getattr(out, field), rtol=1e-10, atol=1e-9
            )


def test_cascades_share_spid_step_one() -> None:
    """With SP-ID's step-1 gains and estimates, the cascade's I_d and head rates are SP-ID's."""
    r = rig("paper")
    spid = SPIDController(r.regressor, r.target, r.gains, r.estimates, r.bounds)
    controller = cascade("paper")
    head = 3 * r.arm.n + r.regressor.l
    for measurement, state in samples(r, controller, seed=3):
        spid_state = spid.initial_state()
        spid_state[:head] = state[:head]
        mine, theirs = controller.step(measurement, state), spid.step(measurement, spid_state)
        np.testing.assert_array_equal(mine.desired_current, theirs.desired_current)
        np.testing.assert_array_equal(mine.state_derivative[:head], theirs.state_derivative[:head])


@pytest.mark.parametrize("name", RIGS)
def test_only_the_oracle_reaches_the_true_model(name: str) -> None:
    """No ArmModel, plant, Actuators or Pinocchio object is reachable from either cascade.

    The oracle, built from the plant, does reach the true ArmModel (it reads J and g): the
    walk finds what it is looking for where it is.
    """
    for controller in (cascade(name), cascade(name, adapt=False)):
        reached = list(_reachable(controller))
        assert len(reached) > 50  # through the regressor, the law and the loop
        assert [type(obj).__name__ for obj in reached if isinstance(obj, FORBIDDEN)] == []
    assert any(isinstance(obj, ArmModel) for obj in _reachable(oracle(name)))


def test_state_layouts_and_estimates() -> None:
    """Cascades: [v, z, θ̂_J, θ̂_K, ξ] (4n + l); the oracle: [ξ] (n); estimates described."""
    r = rig("paper")
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    adaptive = cascade("paper")
    assert adaptive.state_size == 4 * n + l
    blocks = adaptive.unpack_state(adaptive.initial_state())
    np.testing.assert_array_equal(blocks.theta_J, r.estimates.theta_J)
    np.testing.assert_array_equal(blocks.current_integral, np.zeros(n))
    assert [info.name for info in adaptive.estimate_info] == ["theta_J", "theta_K"]
    assert [info.equation for info in adaptive.estimate_info] == ["12", "13"]
    frozen = cascade("paper", adapt=False)
    assert [info.equation for info in frozen.estimate_info] == ["", ""]
    assert all(not info.bounded for info in frozen.estimate_info)
    assert oracle("paper").state_size == n and oracle("paper").estimate_info == ()
    assert oracle("paper").settings()["reads_true_model"] is True


def test_frozen_laws_have_zero_estimate_rates() -> None:
    """frozen() keeps the adaptive cascade's I_d, zeroes its θ̂ rates; the others are their own."""
    r = rig("paper")
    adaptive = cascade("paper")
    frozen = adaptive.frozen()
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    for measurement, state in samples(r, adaptive, seed=5):
        out = frozen.step(measurement, state)
        np.testing.assert_array_equal(out.state_derivative[2 * n : 3 * n + l], 0.0)
        np.testing.assert_allclose(
            out.desired_current, adaptive.step(measurement, state).desired_current
        )
    approximate = cascade("paper", adapt=False)
    assert approximate.frozen() is approximate
    the_oracle = oracle("paper")
    assert the_oracle.frozen() is the_oracle


def test_advance_projects_the_cascade_estimates() -> None:
    """A forward-Euler step past a bound is clipped back into [θ_min, θ_max], θ̂_K ≥ its floor."""
    r = rig("paper")
    controller = cascade("paper")
    state = controller.initial_state()
    rate = np.zeros_like(state)
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    rate[2 * n : 2 * n + l] = 1e3
    rate[2 * n + l : 3 * n + l] = -1e3
    new = controller.advance(state, rate, 1.0)
    np.testing.assert_array_equal(new[2 * n : 2 * n + l], r.bounds.theta_J_max)
    np.testing.assert_array_equal(new[2 * n + l : 3 * n + l], r.bounds.theta_K_min)


def test_invalid_baseline_values_are_named() -> None:
    """A wrong size or sign names the offending value."""
    r = rig("paper")
    with pytest.raises(InvalidParameterError, match="K_p"):
        TakegakiArimotoPD(
            r.plant, r.target, TakegakiArimotoGains([1.0, 2.0, 3.0], 1.0), current_loop("paper")
        )
    with pytest.raises(InvalidParameterError, match="K_d"):
        TakegakiArimotoGains(1.0, -1.0)
    with pytest.raises(InvalidParameterError, match="theta_K"):
        ApproximateJacobianController(
            r.regressor,
            r.target,
            step_one_gains(r),
            r.estimates.theta_J,
            [1.0, -1.0],
            current_loop("paper"),
        )
    with pytest.raises(InvalidParameterError, match="current_loop"):
        AdaptiveJacobianCascade(
            r.regressor,
            r.target,
            step_one_gains(r),
            r.estimates.theta_J,
            r.estimates.theta_K,
            r.bounds,
            current_loop("panda"),
        )
    with pytest.raises(InvalidParameterError, match="L_1/L_2"):
        gains = DesiredCurrentGains(k_p=1.0, K_v=1.0, K_I=1.0, Lambda=1.0, alpha=1.0)
        AdaptiveJacobianCascade(
            r.regressor,
            r.target,
            gains,
            r.estimates.theta_J,
            r.estimates.theta_K,
            r.bounds,
            current_loop("paper"),
        )
