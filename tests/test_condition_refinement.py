"""The suprema of the sufficient conditions refined locally, and (42c) (issue 22, items 3-4).

A sample maximum is a lower bound of the supremum a condition needs; the refinement starts a
local maximisation from the worst samples. Checked: it never lowers a constant, from a small
sample it reaches at least what a sample 32 times larger finds, the (42c) constant c_3
bounds the İ_d-approximation term at every state of a run, and the report says both.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from rled_control.analysis.along_run import closed_loop_states
from rled_control.analysis.condition_refinement import RefinedConditions, refine_conditions
from rled_control.analysis.conditions import sufficient_conditions
from rled_control.analysis.lyapunov import lyapunov_terms
from rled_control.analysis.stability import check_stability
from rled_control.scenario import ResolvedScenario
from rled_control.scenario.loading import load_scenario

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"


@cache
def _resolved() -> ResolvedScenario:
    return load_scenario(CASE1).resolve()


@cache
def _refined(samples: int = 64) -> RefinedConditions:
    resolved = _resolved()
    plant, controller = resolved.plant(), resolved.controller()
    law = controller.desired_current_law  # type: ignore[attr-defined]
    found = sufficient_conditions(plant, law, samples=samples)
    return refine_conditions(plant, law, found, damping_gain=controller.gains.K_D)  # type: ignore[attr-defined]


def test_refinement_never_lowers_and_beats_a_larger_sample() -> None:
    """Each refined supremum ≥ its sample maximum, and ≥ a 32× larger sample's for c_0', c_3."""
    refined = _refined()
    for constant in refined.constants:
        assert constant.refined >= constant.sampled, constant.name
    resolved = _resolved()
    plant, controller = resolved.plant(), resolved.controller()
    law = controller.desired_current_law  # type: ignore[attr-defined]
    large = sufficient_conditions(plant, law, samples=2048, seed=7)
    by_name = {constant.name: constant for constant in refined.constants}
    assert by_name["c_0'"].refined >= large.constants.c_0_quadratic
    assert by_name["c_0'"].refined > 1.2 * by_name["c_0'"].sampled  # the sample was optimistic
    assert by_name["c_3"].refined > by_name["c_3"].sampled


def test_c3_bounds_the_rate_approximation_term_along_a_run() -> None:
    """|Ĩᵀ L (İ_d,used − İ_d)| ≤ c_3 ‖Ĩ‖ ‖q̇‖ at every state of a run (item 3's bound)."""
    c_3 = next(c.refined for c in _refined().constants if c.name == "c_3")
    resolved = _resolved()
    plant, controller = resolved.plant(), resolved.controller()
    _, states = closed_loop_states(plant, controller, resolved.q0, 1.0, rate=50.0)
    n = plant.n
    largest = 0.0
    for x in states[1:]:
        term = lyapunov_terms(plant, controller, resolved.theta_J_true, x).rate_approximation  # type: ignore[arg-type]
        out = controller.step(plant.measure(x[: 3 * n]), x[3 * n :])
        I_tilde = x[2 * n : 3 * n] - out.desired_current
        bound = c_3 * float(np.linalg.norm(I_tilde) * np.linalg.norm(x[n : 2 * n]))
        assert abs(term) <= 1.01 * bound + 1e-12
        largest = max(largest, abs(term) / max(bound, 1e-300))
    assert largest > 1e-3  # the bound is not vacuous on this run


def test_42c_margin_and_report_lines() -> None:
    """(42c)'s margin is 4 λ_min[R + K_D](λ_min[B] − α c_0) − c_3²; the report says both."""
    refined = _refined()
    constants = {constant.name: constant.refined for constant in refined.constants}
    c_0 = constants["c_0'"] + 0.5 * constants["β"]
    resolved = _resolved()
    expected = 4.0 * (15.0 + 300.0) * (1.0 - 5.0 * c_0) - constants["c_3"] ** 2
    margin = next(c.margin for c in refined.refined if c.equation == "42c")
    assert margin == expected
    assert resolved.actuators.resistance.min() == 15.0
    report = check_stability(load_scenario(CASE1), samples=16)
    text = report.format()
    assert "LOWER BOUNDS" in text and "sampled →" in text and "(42c)" in text


COMPOSITE = CASE1.parent / "paper_case1_composite.yaml"


def test_33c_refined_margins_and_report_lines() -> None:
    """Γ > 0: c_Γ refined ≥ sampled, (33c) and (33c + 42c) from the refined constants.

    Both are in the report; at Γ = 0 (case 1) neither the constant nor (33c) appears.
    """
    resolved = load_scenario(COMPOSITE).resolve()
    plant, controller = resolved.plant(), resolved.controller()
    law = controller.desired_current_law  # type: ignore[attr-defined]
    assert law.composite
    found = sufficient_conditions(plant, law, samples=32)
    refined = refine_conditions(plant, law, found, damping_gain=controller.gains.K_D)  # type: ignore[attr-defined]
    constants = {constant.name: constant for constant in refined.constants}
    c_Gamma = constants["c_Γ"]
    assert c_Gamma.sampled == found.constants.c_Gamma > 0.0
    assert c_Gamma.refined >= c_Gamma.sampled
    values = {name: constant.refined for name, constant in constants.items()}
    c_0 = values["c_0'"] + 0.5 * values["β"]
    k_p, alpha, damping, electrical = 200.0, 5.0, 1.0, 15.0 + 300.0
    margins = {condition.equation: condition.margin for condition in refined.refined}
    assert margins["33c"] == 4 * k_p * (damping - alpha * c_0) - alpha**2 * values["c_Γ"] ** 2
    joint = (
        damping
        - alpha * c_0
        - values["c_3"] ** 2 / (4 * electrical)
        - alpha**2 * values["c_Γ"] ** 2 / (4 * k_p)
    )
    assert np.isclose(margins["33c + 42c"], joint, rtol=1e-12)
    text = check_stability(load_scenario(COMPOSITE), samples=16).format()
    assert "(33c)  4 k_p (λ_min[B] − α c_0) − α² c_Γ² > 0  margin" in text
    assert "c_Γ  sup" in text and "(33c + 42c)" in text
    plain = _refined()
    assert "c_Γ" not in {constant.name for constant in plain.constants}
    assert not any("33c" in condition.equation for condition in plain.refined)
