"""Joint-limit avoidance (an extension of the SP-ID law): the barrier and its place in the law.

The barrier's derivatives are checked by finite differences; the controller with the barrier
against its own batch reference form, against finite differences of I_d along its believed
dynamics, and against the cancellation identity of the extended Lyapunov argument
(docs/DESIGN.md); with the barrier off, or never entered, the law is the paper's to the bit;
in closed loop it keeps a joint inside a limit that the paper's law crosses.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from rled_control.controllers import SPIDController
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.errors import InvalidParameterError
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper
from tests.test_spid import RIGS, Rig, numeric_desired_current_rate, random_samples, rig


def _barrier(n: int, lower: float, upper: float, width: float, seed: int = 0) -> LimitAvoidance:
    """A barrier on every joint with limits [lower, upper] and seeded strengths."""
    strength = np.random.default_rng(seed).uniform(0.05, 0.3, n)
    return LimitAvoidance(
        lower=np.full(n, lower), upper=np.full(n, upper), width=np.full(n, width), strength=strength
    )


def test_gradient_and_curvature_are_the_derivatives_of_the_potential() -> None:
    """∇𝓑 and diag ∇²𝓑 equal central differences of 𝓑 and ∇𝓑; all vanish outside the zones."""
    barrier = LimitAvoidance(
        lower=np.array([-1.0, -np.inf, 0.0]),
        upper=np.array([1.0, 2.0, np.inf]),
        width=np.array([0.3, 0.5, 0.2]),
        strength=np.array([0.2, 0.1, 0.4]),
    )
    rng = np.random.default_rng(1)
    h = 1e-6
    eye = np.eye(3)
    for _ in range(300):
        q = rng.uniform(-1.2, 2.2, 3)
        terms = barrier.terms(q)
        numeric = [
            (barrier.potential(q + h * eye[j]) - barrier.potential(q - h * eye[j])) / (2 * h)
            for j in range(3)
        ]
        np.testing.assert_allclose(terms.gradient, numeric, rtol=1e-6, atol=1e-9)
        numeric_curvature = [
            (barrier.terms(q + h * eye[j]).gradient[j] - barrier.terms(q - h * eye[j]).gradient[j])
            / (2 * h)
            for j in range(3)
        ]
        np.testing.assert_allclose(terms.curvature, numeric_curvature, rtol=1e-5, atol=1e-6)
        zone = (q > barrier.upper - barrier.width) | (q < barrier.lower + barrier.width)
        assert np.all(terms.gradient[~zone] == 0.0)
        assert barrier.inside_zone(q) == bool(np.any(zone))
        # the counterpart of (16) inside the limits (d_j ≤ ρ_j): 𝓑 ≥ Σ (ρ_j / 3μ_j) (∂_j 𝓑)²
        if np.all((q >= barrier.lower) & (q <= barrier.upper)):
            bound = np.sum(barrier.width / (3 * barrier.strength) * terms.gradient**2)
            assert float(barrier.potential(q)) >= bound * (1 - 1e-12)


def test_validation() -> None:
    """A zone wider than half the range, a bad strength or NaN is refused, naming the field."""
    base = {
        "lower": np.array([-1.0]),
        "upper": np.array([1.0]),
        "width": np.array([0.2]),
        "strength": np.array([0.1]),
    }
    for field, value in [
        ("width", np.array([1.5])),
        ("width", np.array([0.0])),
        ("strength", np.array([-0.1])),
        ("lower", np.array([np.nan])),
    ]:
        with pytest.raises(InvalidParameterError, match=field):
            LimitAvoidance(**{**base, field: value})
    r = rig("paper")
    with pytest.raises(InvalidParameterError, match="limit_avoidance"):
        r.controller(limit_avoidance=_barrier(3, -1.0, 1.0, 0.2))


@cache
def _barrier_for(name: str) -> LimitAvoidance:
    """Zones that the random samples of :func:`random_samples` (q ∈ [−1.5, 1.5]) often enter."""
    r = rig(name)
    return _barrier(r.arm.n, -1.6, 1.6, 0.7, seed=r.arm.n)


def _samples_in_zones(r: Rig, controller: SPIDController, count: int, seed: int) -> list:
    samples = [
        sample
        for sample in random_samples(r, controller, 4 * count, seed)
        if controller.limit_avoidance is not None
        and controller.limit_avoidance.inside_zone(sample[1].q)
    ]
    assert len(samples) >= count // 2
    return samples[:count]


@pytest.mark.parametrize("name", RIGS)
def test_step_agrees_with_the_batch_reference_form(name: str) -> None:
    """With the barrier active, step() and evaluate_many() give the same outputs."""
    r = rig(name)
    controller = r.controller(limit_avoidance=_barrier_for(name))
    samples = _samples_in_zones(r, controller, 16, seed=3)
    ms = [m for _, m, _ in samples]
    states = np.array([xc for _, _, xc in samples])
    batch = controller.evaluate_many(
        np.array([m.X for m in ms]),
        np.array([m.q for m in ms]),
        np.array([m.qd for m in ms]),
        np.array([m.I for m in ms]),
        states,
    )
    plain = r.controller()
    for i, m in enumerate(ms):
        single = controller.step(m, states[i])
        for field in single._fields:
            np.testing.assert_allclose(
                getattr(single, field), getattr(batch, field)[i], rtol=1e-12, atol=1e-9
            )
        # the barrier really changes the law here
        assert not np.allclose(single.desired_current, plain.step(m, states[i]).desired_current)


@pytest.mark.parametrize("name", RIGS)
def test_desired_current_rate_is_the_total_derivative_with_the_barrier(name: str) -> None:
    """İ_d (with d/dt ∇𝓑 = diag ∇²𝓑 q̇) equals central differences of I_d along (Ĵq̇, q̇, ξ̇)."""
    r = rig(name)
    controller = r.controller(limit_avoidance=_barrier_for(name))
    for _, m, xc in _samples_in_zones(r, controller, 8, seed=5):
        analytic, numeric, scale = numeric_desired_current_rate(controller, r.regressor, m, xc)
        np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("name", RIGS)
def test_torque_constant_adaptation_cancels_the_barrier_transmission_term(name: str) -> None:
    """(13) with p = Ĵᵀs + ∇𝓑 cancels the transmission error of the task *and* barrier torque.

    k_p Δθ_Kᵀ K̂_N⁻¹ L₂⁻¹ θ̂̇_K = k_p q̇ᵀ (I − K_N K̂_N⁻¹) (Ĵᵀ s(e) + ∇𝓑(q)), true K_N.
    """
    r = rig(name)
    barrier = _barrier_for(name)
    controller = r.controller(limit_avoidance=barrier)
    n, l = r.arm.n, r.regressor.l  # noqa: E741
    K_N = r.plant.actuators.torque_constant
    for _, m, xc in _samples_in_zones(r, controller, 8, seed=11):
        out = controller.step(m, xc)
        blocks = controller.unpack_state(xc)
        rate = out.state_derivative[2 * n + l : 3 * n + l]
        s = controller.saturation.s(out.error)
        p = r.regressor.jacobian(m.q, blocks.theta_J).T @ s + barrier.terms(m.q).gradient
        lhs = r.gains.k_p * (K_N - blocks.theta_K) @ (rate / blocks.theta_K / r.gains.L_2)
        rhs = r.gains.k_p * m.qd @ ((1.0 - K_N / blocks.theta_K) * p)
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9)


def test_a_barrier_never_entered_is_the_papers_law_to_the_bit() -> None:
    """Paper case 1, 1.5 s: no barrier and a barrier whose zones are never entered agree exactly."""
    q0 = paper.initial_joints()
    plain = run_closed_loop(paper.plant(), paper.controller(1), q0, 1.5, progress=False)
    far = _barrier(2, -50.0, 50.0, 1.0)
    base = paper.controller(1)
    guarded = SPIDController(
        base.regressor,
        base.target,
        base.gains,
        base.initial_estimates,
        base.bounds,
        limit_avoidance=far,
    )
    with_barrier = run_closed_loop(paper.plant(), guarded, q0, 1.5, progress=False)
    for field in ("q", "qd", "I", "u", "theta_J", "theta_K"):
        np.testing.assert_array_equal(getattr(plain, field), getattr(with_barrier, field))


def test_the_barrier_keeps_a_joint_inside_a_limit_the_papers_law_crosses() -> None:
    """Paper case 1 with an upper limit on q2 below its path: crossed without, kept with.

    The plant has no stops here, so only the law can keep the joint inside.
    """
    q0 = paper.initial_joints()
    free = run_closed_loop(paper.plant(), paper.controller(1), q0, 4.0, progress=False)
    peak = float(np.max(free.q[:, 1]))
    limit = q0[1] + 0.6 * (peak - q0[1])  # the paper's law crosses it by 40 % of the swing
    barrier = LimitAvoidance(
        lower=np.array([-np.inf, -np.inf]),
        upper=np.array([np.inf, limit]),
        width=np.array([0.1, 0.25 * (limit - q0[1])]),
        strength=np.array([0.0, 2.0]),
    )
    base = paper.controller(1)
    guarded = SPIDController(
        base.regressor,
        base.target,
        base.gains,
        base.initial_estimates,
        base.bounds,
        limit_avoidance=barrier,
    )
    kept = run_closed_loop(paper.plant(), guarded, q0, 4.0, progress=False)
    assert peak > limit + 0.05
    assert float(np.max(kept.q[:, 1])) < limit
