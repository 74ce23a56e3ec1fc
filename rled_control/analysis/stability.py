"""The stability check of a scenario: the paper's sufficient conditions and the exact local test.

:func:`check_stability` evaluates, for a scenario's controller and gains,

1. the paper's sufficient conditions (20), (33), (34) on samples, and (33c) with the
   composite term (Γ > 0)
   (:func:`rled_control.analysis.conditions.sufficient_conditions`; for the laws built on the
   paper's step 1: ``spid`` and the two cascades, whose Lemma assumes Ĩ = 0), each with its
   margin, and the sample they were estimated on;
2. the exact local test (:func:`rled_control.analysis.linearization.linearise_closed_loop`): the
   eigenvalues of the closed loop linearised at its rest at the target, estimates frozen at
   a stated point (``frozen_at``: the initial estimates, those a run of the scenario ends
   with, or both; the modes differ, issue 22 item 6), with the slowest, fastest and
   least-damped modes and the verdict ``stable`` or ``unstable`` (unstable when any point
   tested is).

The conditions are sufficient: a failed one proves nothing about the loop, and the local test
says nothing beyond the neighbourhood of the target. :meth:`StabilityReport.format` writes
both as text (``rled-control check`` prints it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from rled_control.analysis.condition_refinement import RefinedConditions, refine_conditions
from rled_control.analysis.conditions import (
    SAMPLE_COUNT,
    SufficientConditions,
    sufficient_conditions,
)
from rled_control.analysis.linearization import LinearisedLoop, Mode, linearise_closed_loop

if TYPE_CHECKING:
    from rled_control.scenario import ResolvedScenario, Scenario

__all__ = ["FROZEN_POINTS", "StabilityReport", "check_stability"]

#: Where the local test may freeze the estimates: at their initial values, at those a run of
#: the scenario ends with, or at both.
FROZEN_POINTS = ("initial", "final", "both")


@dataclass(frozen=True)
class StabilityReport:
    """Both stability tests of one scenario.

    Attributes:
        scenario: the scenario's name.
        controller: the controller type.
        reads_true_model: whether that type is an oracle.
        conditions: the paper's sufficient conditions, or ``None`` for a controller without
            the paper's step 1 (``ta_pd``).
        local: the linearised closed loop (the first point tested).
        others: the loops linearised at the other points tested (``frozen_at="both"``).
        refined: the conditions with each supremum maximised locally from its worst samples,
            and (42c) for SP-ID (:mod:`rled_control.analysis.condition_refinement`), or ``None``.
        stability_result: which result of the paper the conditions are for this type's
            gains (the type's declared ``stability_result``): ``"theorem"`` (the whole loop)
            or ``"lemma"`` (step 1 alone, with I = I_d).
    """

    scenario: str | None
    controller: str
    reads_true_model: bool
    conditions: SufficientConditions | None
    local: LinearisedLoop
    others: tuple[LinearisedLoop, ...] = ()
    refined: RefinedConditions | None = None
    stability_result: Literal["theorem", "lemma"] = "lemma"

    @property
    def conditions_hold(self) -> bool | None:
        """Whether (20), (33), (34) all hold on the sample (``None``: not applicable)."""
        return None if self.conditions is None else self.conditions.hold

    @property
    def verdict(self) -> str:
        """``"stable"`` or ``"unstable"``: the local test's."""
        stable = self.local.stable and all(other.stable for other in self.others)
        return "stable" if stable else "unstable"

    @property
    def stable(self) -> bool:
        """Whether the local test says stable at every point tested."""
        return self.verdict == "stable"

    def format(self) -> str:
        """The report as text: the sampled conditions with margins, then the local test."""
        oracle = " (ORACLE: reads the true model)" if self.reads_true_model else ""
        lines = [f"Stability check: {self.scenario or '(unnamed)'}, controller {self.controller}"]
        lines[0] += oracle
        lines.append("")
        lines.extend(self._condition_lines())
        lines.append("")
        lines.extend(self._local_lines())
        return "\n".join(lines)

    def _condition_lines(self) -> list[str]:
        head = "The paper's sufficient conditions (20), (33), (34)"
        if self.conditions is None:
            return [
                f"{head}: not applicable. They concern the paper's step 1, (9)-(15), which "
                f"{self.controller} does not use.",
            ]
        found = self.conditions
        sample, constants = found.sample, found.constants
        vertices = (
            f"all {sample.vertices} vertices"
            if sample.all_vertices
            else f"{sample.vertices} seeded vertices"
        )
        adapts = any(low != high for low, high in sample.theta_J_ranges)
        theta = (
            f"θ̂_J in {_ranges(sample.theta_J_ranges)} m ({vertices} of the box for (20), "
            f"uniform in it for (24)-(25))"
            if adapts
            else f"θ̂_J = {_numbers([low for low, _ in sample.theta_J_ranges])} m (not adapted)"
        )
        if any(condition.equation == "33c" for condition in found.conditions):
            head += " and, for the composite term (Γ > 0), (33c)"
        lines = [
            f"{head}: SAMPLED ESTIMATES of constants the paper only asserts exist.",
            f"  {self._which()}",
            f"  sample: {sample.count} configurations q uniform in the joint limits "
            f"{_ranges(sample.joint_ranges)} rad or m (seed {sample.seed});",
            f"          {theta};",
            f"          θ̂_K = {_numbers(sample.theta_K)} N·m/A (its initial value); q̇ on the "
            f"boundary of |q̇_j| ≤ {_numbers(sample.speed_bound)} rad/s or m/s "
            f"({sample.speed_source}).",
            f"  constants: ĉ = {constants.c_hat:.4g} (inf S/s²), "
            f"λ_m = {constants.lambda_m:.4g} (max λ_max[Ĵ M Ĵᵀ]), "
            f"λ_min[B] = {constants.damping_min:.4g}",
            f"             k_0 = {constants.k_0:.4g}: {constants.k_0_reason}",
            f"             c_0 = {constants.c_0:.4g} (= {constants.c_0_quadratic:.4g} from "
            f"−ṡᵀĴMq̇ + β/2), c_1 = {constants.c_1:.4g} (= β/2, β = {constants.beta:.4g}; the "
            "split is stated in rled_control/analysis/conditions.py)",
            f"  gains: k_p = {found.gains['k_p']:g}, α = {found.gains['alpha']:g}",
        ]
        if any(condition.equation == "33c" for condition in found.conditions):
            lines.insert(
                -1,
                f"             c_Γ = {constants.c_Gamma:.4g} (max_q ‖Γ^½ Y_h L₁ B_s‖: the "
                "composite part of dĴ/dt, bounded apart by (33c); c_0, c_1 are law (12)'s)",
            )
        width = max(len(condition.statement) for condition in found.conditions)
        label = max(len(condition.equation) for condition in found.conditions) + 2
        for condition in found.conditions:
            status = "holds" if condition.holds else "FAILED"
            lines.append(
                f"  {'(' + condition.equation + ')':<{label}}  "
                f"{condition.statement:<{width}}  margin {condition.margin:>11.4g}  {status}"
            )
        held = sum(condition.holds for condition in found.conditions)
        lines.append(
            f"  {held} of {len(found.conditions)} hold on the sample (sufficient conditions: a "
            "failed one proves nothing about stability)."
        )
        if self.refined is not None:
            lines.extend(self.refined.format())
        return lines

    def _which(self) -> str:
        if self.stability_result == "theorem":
            return f"These are the Theorem's conditions for {self.controller}'s gains."
        return (
            f"For {self.controller} these are the Lemma's (step 1 alone, with I = I_d), which "
            "its PI current loop does not guarantee."
        )

    def _local_lines(self) -> list[str]:
        lines: list[str] = []
        for local in (self.local, *self.others):
            lines.extend(self._one_local(local))
        lines.append(f"verdict: {self.verdict}")
        return lines

    @staticmethod
    def _one_local(local: LinearisedLoop) -> list[str]:
        n = (local.jacobian.shape[0] - len(local.dynamic)) // 3  # (q, q̇, I) and the dynamic
        return [
            "Exact local test: the closed loop linearised at its rest at the target, estimates "
            f"frozen at the {local.frozen_at}.",
            f"  rest: q* = {_numbers(local.state[:n])} rad or m, "
            f"I* = {_numbers(local.state[2 * n : 3 * n])} A",
            f"  {len(local.modes)} modes, {local.marginal} marginal (self-motions, counted apart)",
            f"  slowest:      {_mode(local.slowest)}",
            f"  fastest:      {_mode(local.fastest)}",
            f"  least damped: {_mode(local.least_damped)}",
        ]


def _mode(mode: Mode) -> str:
    value = mode.eigenvalue
    sign = "+" if value.imag >= 0 else "−"
    return (
        f"λ = {value.real:.4g} {sign} {abs(value.imag):.4g}j 1/s "
        f"(decay rate {mode.rate:.4g} 1/s, damping ratio ζ = {mode.damping:.3f})"
    )


def _numbers(values: ArrayLike) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in np.asarray(values).reshape(-1)) + "]"


def _ranges(ranges: tuple[tuple[float, float], ...]) -> str:
    return " × ".join(
        f"[{low:.4g}, {high:.4g}]" if math.isfinite(low) or math.isfinite(high) else "ℝ"
        for low, high in ranges
    )


def check_stability(
    scenario: Scenario | ResolvedScenario,
    *,
    speed_bound: ArrayLike | None = None,
    samples: int = SAMPLE_COUNT,
    seed: int = 0,
    frozen_at: str = "initial",
) -> StabilityReport:
    """Both stability tests for a scenario's controller and gains (module docstring).

    Args:
        scenario: the scenario (resolved here when it is not).
        speed_bound: the joint-speed bound ω_j of (25), a scalar or (n,) [rad/s]; default
            the URDF's velocity limits.
        samples: sampled configurations of the conditions.
        seed: seed of the samples.
        frozen_at: one of :data:`FROZEN_POINTS`: freeze the estimates of the local test at
            their initial values, at those a run of the scenario (its horizon and
            settings) ends with, or test both.

    Raises:
        ConfigError: the scenario fails a model-level check.
        InvalidParameterError: no finite speed bound (the URDF gives none and none is given).
        EquilibriumNotFoundError: the frozen loop has no rest at the target.
        InvalidParameterError: an unknown ``frozen_at``.
        SimulationDivergedError: the run for ``"final"`` diverged.
    """
    from rled_control.errors import InvalidParameterError
    from rled_control.scenario import ResolvedScenario

    if frozen_at not in FROZEN_POINTS:
        raise InvalidParameterError("frozen_at", frozen_at, f"must be one of {FROZEN_POINTS}")
    resolved = scenario if isinstance(scenario, ResolvedScenario) else scenario.resolve()
    plant = resolved.plant()
    controller = resolved.controller()
    law = controller.desired_current_law
    conditions = (
        None
        if law is None
        else sufficient_conditions(plant, law, speed_bound=speed_bound, samples=samples, seed=seed)
    )
    refined = None
    if law is not None and conditions is not None:
        gains = getattr(controller, "gains", None)
        refined = refine_conditions(
            plant,
            law,
            conditions,
            damping_gain=getattr(gains, "K_D", None) if controller.name == "spid" else None,
            speed_bound=speed_bound,
        )
    loops = []
    if frozen_at in ("initial", "both"):
        loops.append(linearise_closed_loop(plant, controller, resolved.q0))
    if frozen_at in ("final", "both"):
        from rled_control.simulation import run_closed_loop

        horizon = float(resolved.scenario.horizon)
        run = run_closed_loop(
            plant, controller, resolved.q0, horizon, resolved.simulation, progress=False
        )
        loops.append(
            linearise_closed_loop(
                plant,
                controller,
                resolved.q0,
                controller_state=run.final_controller_state,
                frozen_at=f"estimates a {horizon:g} s run of the scenario ends with",
            )
        )
    return StabilityReport(
        scenario=resolved.scenario.name,
        controller=resolved.controller_type.name,
        reads_true_model=resolved.controller_type.reads_true_model,
        conditions=conditions,
        local=loops[0],
        others=tuple(loops[1:]),
        refined=refined,
        stability_result=resolved.controller_type.stability_result,
    )
