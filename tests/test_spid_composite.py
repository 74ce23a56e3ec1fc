"""The composite kinematic law of the SP-ID controller (DESIGN.md section 5).

θ̂̇_J = Φ₁ L₁ [Y_Jᵀ(q, q̇) s(e) − Y_hᵀ(q) Γ ε], ε = h(q, θ̂_J) − X. Checked against a
hand-written evaluation of the equation, the batch reference form, the Lyapunov identity it
is built for (computed with the true plant, which only the test may see), the projection
inequality, the İ_d finite difference, and closed-loop runs on the paper's case 1 and a UR5.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import numpy as np
import pytest

from rled_control.controllers import SPIDController, SPIDGains
from rled_control.errors import InvalidParameterError
from rled_control.results.result import SimulationResult
from rled_control.scenario import ResolvedScenario, load_scenario
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper
from tests.arms import REPO
from tests.test_spid import RIGS, Rig, numeric_desired_current_rate, random_samples, rig

#: Γ per task axis of each rig (non-uniform, to catch index mix-ups)
GAMMA = {"paper": np.array([3.0, 7.0]), "panda": np.array([2.0, 5.0, 9.0])}


def composite_rig(name: str) -> Rig:
    """The rig of tests/test_spid.py with Γ = GAMMA[name]."""
    base = rig(name)
    return dataclasses.replace(base, gains=dataclasses.replace(base.gains, Gamma=GAMMA[name]))


class PaperLawRegressor:
    """A regressor without h and Y_h: the paper's law (12) must never ask for them."""

    def __init__(self, inner: Any) -> None:
        self.names, self.n, self.m, self.l = inner.names, inner.n, inner.m, inner.l
        self.jacobian, self.Y, self.jacobian_dot = inner.jacobian, inner.Y, inner.jacobian_dot


def _blocks(controller: SPIDController, derivative: np.ndarray) -> Any:
    return controller.unpack_state(derivative)


# ------------------------------------------------------------------- Γ = 0: the paper's law


@pytest.mark.parametrize("name", RIGS)
def test_zero_gamma_never_evaluates_the_composite_term(name: str) -> None:
    """Γ = 0 (default or explicit) gives bit-identical outputs to a regressor without h, Y_h.

    The composite term is skipped, not multiplied by zero: a regressor that lacks
    ``position`` and ``Y_h`` works, and step() and evaluate_many() agree to the bit.
    """
    base = rig(name)
    paper_law = SPIDController(
        PaperLawRegressor(base.regressor), base.target, base.gains, base.estimates, base.bounds
    )
    explicit = dataclasses.replace(base.gains, Gamma=0.0)
    assert not explicit.composite and not base.gains.composite
    zero = SPIDController(base.regressor, base.target, explicit, base.estimates, base.bounds)
    samples = list(random_samples(base, zero, 8, seed=101))
    for _, m, xc in samples:
        for got, want in zip(zero.step(m, xc), paper_law.step(m, xc), strict=True):
            np.testing.assert_array_equal(got, want)
    batch = [np.array(v) for v in zip(*[(m.X, m.q, m.qd, m.I) for _, m, _ in samples], strict=True)]
    states = np.array([xc for _, _, xc in samples])
    for got, want in zip(
        zero.evaluate_many(*batch, states), paper_law.evaluate_many(*batch, states), strict=True
    ):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_zero_gamma_reproduces_the_paper_trajectories_exactly(mode: str) -> None:
    """Paper case 1, 1.5 s: Γ = 0 given explicitly equals the paper-law controller, bit for bit.

    The reference controller has a regressor without h and Y_h (so it runs law (12) only).
    Both run on the Python path (the reference's wrapped regressor has no compiled
    functions; the compiled path's equality is tests/test_compiled.py's).
    """
    resolved = paper_case()
    spid = resolved.controller_settings
    reference = SPIDController(
        PaperLawRegressor(resolved.regressor),
        resolved.target,
        spid.gains,
        spid.estimates,
        spid.bounds,
        saturation=spid.saturation,
    )
    zero = composite_controller(resolved, 0.0)
    settings = dataclasses.replace(
        resolved.simulation, mode=mode, output_rate=200.0, backend="python"
    )
    runs = [
        run_closed_loop(resolved.plant(), c, resolved.q0, 1.5, settings) for c in (reference, zero)
    ]
    for field in ("t", "q", "qd", "I", "I_d", "u", "X", "theta_J", "theta_K", "theta_L"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field), field)


# ------------------------------------------------------------------------- the law itself


@pytest.mark.parametrize("name", RIGS)
def test_composite_rate_is_the_hand_written_equation(name: str) -> None:
    """θ̂̇_J = L₁ [Y_Jᵀ s(e) − Y_hᵀ Γ (h(q, θ̂_J) − X)] on random interior states.

    Written out with the regressor's Y, Y_h and position; every other block of the state
    derivative and I_d equal those of the Γ = 0 controller (only θ̂̇_J, hence İ_d and the
    voltage, change).
    """
    r = composite_rig(name)
    controller, paper_law = r.controller(), rig(name).controller()
    assert controller.gains.composite
    changed = 0.0
    for _, m, xc in random_samples(r, controller, 10, seed=103):
        theta = controller.unpack_state(xc).theta_J
        s = controller.saturation.s(m.X - r.target)
        epsilon = r.regressor.position(m.q, theta) - m.X
        expected = r.gains.L_1 * (
            r.regressor.Y(m.q, m.qd).T @ s - r.regressor.Y_h(m.q).T @ (GAMMA[name] * epsilon)
        )
        out, reference = controller.step(m, xc), paper_law.step(m, xc)
        got, want = _blocks(controller, out.state_derivative), _blocks(paper_law, reference[1])
        np.testing.assert_allclose(got.theta_J, expected, rtol=1e-12, atol=1e-12)
        for block in ("v", "z", "theta_K"):
            np.testing.assert_array_equal(getattr(got, block), getattr(want, block))
        np.testing.assert_array_equal(out.desired_current, reference.desired_current)
        changed = max(changed, float(np.max(np.abs(got.theta_J - want.theta_J))))
    assert changed > 1e-3  # the composite term is not negligible on these samples


@pytest.mark.parametrize("name", RIGS)
def test_composite_step_agrees_with_the_batch_reference_form(name: str) -> None:
    """step() and evaluate_many() agree with Γ > 0, also with θ̂_J on its bounds (Φ₁ active)."""
    r = composite_rig(name)
    controller = r.controller()
    samples = list(random_samples(r, controller, 18, seed=107))
    states = np.array([xc for _, _, xc in samples])
    sl_J = slice(2 * r.arm.n, 2 * r.arm.n + r.regressor.l)
    states[::3, sl_J] = r.bounds.theta_J_max
    states[1::3, sl_J] = r.bounds.theta_J_min
    measurements = [m for _, m, _ in samples]
    batch = controller.evaluate_many(
        *(np.array([getattr(m, f) for m in measurements]) for f in ("X", "q", "qd", "I")),
        states,
    )
    for i, measurement in enumerate(measurements):
        single = controller.step(measurement, states[i])
        for field in single._fields:
            np.testing.assert_allclose(
                getattr(single, field), getattr(batch, field)[i], rtol=1e-12, atol=1e-9
            )


@pytest.mark.parametrize("name", RIGS)
def test_composite_term_adds_minus_kp_epsilon_gamma_epsilon_to_the_lyapunov_derivative(
    name: str,
) -> None:
    """k_p Δθ_Jᵀ L₁⁻¹ θ̂̇_J = k_p s(e)ᵀ (J − Ĵ) q̇ + k_p εᵀ Γ ε, inside the box (DESIGN §4).

    With the TRUE Jacobian and true θ_J: the paper's cancellation (27) still holds and the
    composite term adds exactly k_p εᵀΓε = k_p Δθ_Jᵀ Y_hᵀ Γ Y_h Δθ_J ≥ 0 to W₁ (−V̇₁).
    """
    r = composite_rig(name)
    controller = r.controller()
    theta_true = r.regressor.theta_nominal
    sl = slice(2 * r.arm.n, 2 * r.arm.n + r.regressor.l)
    for _, m, xc in random_samples(r, controller, 10, seed=109):
        out = controller.step(m, xc)
        theta_hat = xc[sl]
        rate = out.state_derivative[sl]
        s = controller.saturation.s(out.error)
        delta = theta_true - theta_hat
        epsilon = r.regressor.position(m.q, theta_hat) - m.X
        np.testing.assert_allclose(epsilon, -r.regressor.Y_h(m.q) @ delta, atol=1e-12)
        lhs = r.gains.k_p * delta @ (rate / r.gains.L_1)
        J_hat = r.regressor.jacobian(m.q, theta_hat)
        rhs = r.gains.k_p * (
            s @ ((r.arm.jacobian(m.q) - J_hat) @ m.qd) + epsilon @ (GAMMA[name] * epsilon)
        )
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9)


def test_projection_keeps_the_composite_term_dissipative() -> None:
    """On the bounds, Δθ_Jᵀ (I − Φ₁) ρ ≤ 0 for the composite raw rate ρ (the sign (30) needs).

    So k_p Δθ_Jᵀ L₁⁻¹ θ̂̇_J ≥ k_p sᵀ(J − Ĵ)q̇ + k_p εᵀΓε: projection only adds to W₁. The
    blocked case occurs (the check can fail).
    """
    r = composite_rig("paper")
    controller = r.controller()
    theta_true = r.regressor.theta_nominal
    sl = slice(4, 7)
    blocked = 0
    for _, m, xc in random_samples(r, controller, 30, seed=113):
        for bound in (r.bounds.theta_J_max, r.bounds.theta_J_min):
            x = xc.copy()
            x[sl] = bound
            out = controller.step(m, x)
            s = controller.saturation.s(out.error)
            epsilon = r.regressor.position(m.q, bound) - m.X
            weighted = GAMMA["paper"] * epsilon
            raw = r.regressor.Y(m.q, m.qd).T @ s - r.regressor.Y_h(m.q).T @ weighted
            projected = out.state_derivative[sl] / r.gains.L_1
            removed = raw - projected  # (I − Φ₁) ρ
            assert (theta_true - bound) @ removed <= 1e-12
            blocked += int(np.count_nonzero(removed))
            J_hat = r.regressor.jacobian(m.q, bound)
            lyapunov = (theta_true - bound) @ projected
            floor = s @ ((r.arm.jacobian(m.q) - J_hat) @ m.qd) + epsilon @ weighted
            assert lyapunov >= floor - 1e-9
    assert blocked > 10


@pytest.mark.parametrize("name", RIGS)
def test_desired_current_rate_includes_the_composite_rate(name: str) -> None:
    """İ_d is the total derivative of I_d along (Ĵq̇, q̇, ξ̇) with the composite θ̂̇_J.

    Central differences of I_d(X, q, ξ), as in tests/test_spid.py; the composite rate of
    θ̂_J enters İ_d through dĴ/dt (a wrong or missing term would fail the comparison).
    """
    r = composite_rig(name)
    controller = r.controller()
    for _, m, xc in random_samples(r, controller, 8, seed=127):
        analytic, numeric, scale = numeric_desired_current_rate(controller, r.regressor, m, xc)
        np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * scale)
        # and the paper-law rate differs: the composite θ̂̇_J does reach İ_d
        paper_rate = rig(name).controller().step(m, xc).desired_current_rate
        assert np.max(np.abs(paper_rate - analytic)) > 1e-6 * scale


# ---------------------------------------------------------------------------- validation

BAD_GAMMA = {
    "negative": (-1.0, ">= 0"),
    "negative entry": ([1.0, -0.5], ">= 0"),
    "nan": (float("nan"), "finite"),
    "inf": ([1.0, float("inf")], "finite"),
    "full matrix": ([[1.0, 0.5], [0.5, 1.0]], "diagonal"),
    "string": ("big", "number"),
}


@pytest.mark.parametrize("case", list(BAD_GAMMA), ids=list(BAD_GAMMA))
def test_invalid_gamma_is_rejected_with_its_name(case: str) -> None:
    """A negative, non-finite, non-diagonal or non-numeric Γ is an InvalidParameterError."""
    value, message = BAD_GAMMA[case]
    with pytest.raises(InvalidParameterError, match=f"invalid Gamma.*{message}") as info:
        paper.gains(Gamma=value)  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError) and info.value.value is value


def test_gamma_must_have_one_entry_per_task_axis() -> None:
    """Γ with l or n entries instead of m is rejected by the controller, naming the axes."""
    with pytest.raises(InvalidParameterError, match="invalid Gamma.*2 entries.*task axes"):
        paper.controller(1, Gamma=[1.0, 1.0, 1.0])


def test_gamma_is_a_diagonal_gain_that_round_trips() -> None:
    """Γ accepts a scalar, a diagonal or a diagonal matrix; 0 by default; to_dict round-trips."""
    assert paper.gains().to_dict()["Gamma"] == 0.0 and not paper.gains().composite
    matrix = paper.gains(Gamma=[[2.0, 0.0], [0.0, 3.0]])  # type: ignore[arg-type]
    np.testing.assert_array_equal(matrix.Gamma, [2.0, 3.0])
    assert matrix.to_dict()["Gamma"] == [2.0, 3.0]
    assert paper.gains(Gamma=[0.0, 4.0]).composite  # type: ignore[arg-type]
    assert SPIDGains(**{**paper.GAINS, **matrix.to_dict()}).to_dict() == matrix.to_dict()


# --------------------------------------------------------------------------- closed loop


@cache
def paper_case(case: int = 1) -> ResolvedScenario:
    """configs/paper_case1.yaml (or case 2), resolved."""
    return load_scenario(REPO / "configs" / f"paper_case{case}.yaml").resolve()


def composite_controller(resolved: ResolvedScenario, gamma: Any) -> SPIDController:
    """The scenario's controller with Γ = ``gamma``."""
    gains = resolved.controller_settings.gains
    return resolved.controller().with_gains(dataclasses.replace(gains, Gamma=gamma))


def believed_tip_error(controller: SPIDController, result: SimulationResult) -> np.ndarray:
    """‖h(q, θ̂_J) − X‖ along a run (N,)."""
    error = controller.prediction_error_many(result.X, result.q, result.theta_J)
    return np.asarray(np.linalg.norm(error, axis=1))


def window_maxima(t: np.ndarray, values: np.ndarray, width: float) -> np.ndarray:
    """The largest value in each window [k w, (k + 1) w) of the run."""
    index = np.floor(t / width + 1e-9).astype(int)
    return np.array([values[index == k].max() for k in range(index.max())])


@pytest.mark.parametrize("case", [1, 2])
def test_paper_case_believed_tip_converges_onto_the_true_tip_while_regulating(case: int) -> None:
    """The paper cases with configs/paper_case1_composite.yaml's Γ = 15.6, against Γ = 0.

    Case 1 runs that config itself; case 2 its own config with the same Γ. The largest
    ‖h(q, θ̂_J) − X‖ of each 1 s window decreases while it is above 1 µm and ends below
    10 µm, a thousandth of what Γ = 0 leaves (29 and 93 mm); the paper's tolerances still
    hold (‖e‖ ≤ 1 mm from 5 s on, ≤ 0.2 mm at 10 s).
    """
    composite_config = load_scenario(REPO / "configs" / "paper_case1_composite.yaml").resolve()
    gamma = composite_config.controller_settings.gains.Gamma
    np.testing.assert_array_equal(gamma, [15.6, 15.6])
    resolved = paper_case(case)
    controllers = {
        "paper": composite_controller(resolved, 0.0),
        "composite": composite_config.controller()
        if case == 1
        else composite_controller(resolved, gamma),
    }
    runs = {}
    for label, controller in controllers.items():
        settings = dataclasses.replace(resolved.simulation, output_rate=100.0)
        result = run_closed_loop(resolved.plant(), controller, resolved.q0, 10.0, settings)
        runs[label] = (believed_tip_error(controller, result), result)
    epsilon, result = runs["composite"]
    maxima = window_maxima(result.t, epsilon, 1.0)
    active = maxima[maxima > 1e-6]
    assert active.size >= 2 and np.all(np.diff(active) < 0.0)
    assert epsilon[-1] < 1e-5 and epsilon[-1] < 1e-3 * runs["paper"][0][-1]
    error = np.linalg.norm(result.e, axis=1)
    assert np.max(error[result.t >= 5.0]) < 1e-3 and error[-1] < 2e-4


def test_any_arm_defaults_add_the_rule_gamma_which_pins_the_believed_tip() -> None:
    """UR5 by the default rules (±20 % kinematic, ±30 % actuator errors): Γ is the rule's.

    The builder's Γ is :func:`composite_gain` of its other gains (``composite=False`` gives
    Γ = 0). Both runs settle within 1 mm before the horizon and end within 0.1 mm; the
    believed tip ends within 0.1 mm of the tip with the composite term, and more than 1 cm
    away without it.
    """
    from rled_control.design.defaults import composite_gain
    from rled_control.design.from_arm import scenario_from_arm, start_configuration
    from tests.arms import load_arm
    from tests.test_builder import reachable_target

    arm = load_arm("ur5")
    target = reachable_target(arm, start_configuration(arm)).tolist()
    finals = {}
    for composite in (True, False):
        scenario = scenario_from_arm(
            arm, target, kinematic_error=0.2, actuator_error=0.3, seed=0, composite=composite
        )
        resolved = scenario.resolve()
        gains = resolved.controller_settings.gains
        if composite:
            without = dataclasses.replace(gains, Gamma=0.0)
            rule = composite_gain(arm, resolved.regressor, without, start=resolved.q0)
            np.testing.assert_allclose(gains.Gamma, rule.Gamma, rtol=1e-12)
        else:
            assert not gains.composite
        controller = resolved.controller()
        settings = dataclasses.replace(resolved.simulation, output_rate=50.0)
        result = run_closed_loop(
            resolved.plant(), controller, resolved.q0, scenario.horizon, settings
        )
        settling = result.settling_time()
        assert settling is not None and settling < scenario.horizon
        assert result.error_norm[-1] < 1e-4
        epsilon = believed_tip_error(controller, result)
        finals[composite] = epsilon[-1]
        if composite:  # ‖ε‖ falls: its values at every fifth of the run decrease
            fifths = epsilon[:: max(1, epsilon.size // 5)]
            assert np.all(np.diff(fifths) < 0.0), fifths
    assert finals[True] < 1e-4 and finals[False] > 1e-2


def test_with_gains_and_retargeted_keep_everything_else() -> None:
    """with_gains(g) and retargeted(x) change only the gains or the target of the controller."""
    base, composite = rig("paper").controller(), composite_rig("paper").gains
    for other, gains, target in (
        (base.with_gains(composite), composite, base.target),
        (base.retargeted([0.6, 0.3]), base.gains, np.array([0.6, 0.3])),
    ):
        assert other.gains is gains and other.regressor is base.regressor
        np.testing.assert_array_equal(other.target, target)
        assert other.initial_estimates is base.initial_estimates and other.bounds is base.bounds
        assert other.saturation is base.saturation and other.adapt == base.adapt
        assert other.limit_avoidance is base.limit_avoidance
        np.testing.assert_array_equal(other.initial_state(), base.initial_state())
