r"""SP-ID's Lyapunov identities checked along a closed-loop run (issue 22; DESIGN.md section 11).

:func:`closed_loop_states` integrates the closed loop of a scenario with every state kept
(the record of a run does not hold v and z); :func:`along_run` evaluates, at each state,
:math:`\dot V` along the right-hand side against :math:`-W` plus the named terms of
:func:`rled_control.analysis.lyapunov.lyapunov_terms`, and reports the largest residual
relative to :math:`\max |W|` (:class:`AlongRun`), the intervals where W < 0, and the central
difference of V along the recorded states beside it. ``centred_at_rest`` checks the
argument centred at the rest (item 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rled_control.analysis.lyapunov import (
    ARGUMENT_COMPLETE,
    DIRECTION_STEP,
    LyapunovTerms,
    centred_model,
    closed_loop_rhs,
    lyapunov_model,
    lyapunov_values,
    terms_at,
)
from rled_control.analysis.lyapunov_path import PATH_TERMS, near_a_knot
from rled_control.analysis.lyapunov_shaping import SHAPING_TERMS
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.controllers.spid import SPIDController
    from rled_control.plant import RLEDPlant

__all__ = ["AlongRun", "along_run", "closed_loop_states", "negative_intervals"]

Array = np.ndarray


def closed_loop_states(
    plant: RLEDPlant,
    controller: SPIDController,
    q0: ArrayLike,
    horizon: float,
    *,
    rate: float = 200.0,
    method: str = "LSODA",
    rtol: float = 1e-9,
    atol: float = 1e-11,
) -> tuple[Array, Array]:
    """Integrate the closed loop from rest at q0 (DESIGN A9); the full states at ``rate`` Hz.

    :class:`~rled_control.results.result.SimulationResult` records the estimates but not v and z,
    which V₁ needs: this integrates the same right-hand side (the Python path's,
    :func:`closed_loop_rhs`) with SciPy's ``solve_ivp`` and keeps every state.

    Returns:
        (times (N,), states (N, 3n + state_size)).

    Raises:
        InvalidParameterError: a horizon or rate that is not positive and finite.
        RuntimeError: the solver failed (its message).
    """
    from scipy.integrate import solve_ivp

    if not (math.isfinite(horizon) and horizon > 0.0):
        raise InvalidParameterError("horizon", horizon, "must be positive and finite")
    if not (math.isfinite(rate) and rate > 0.0):
        raise InvalidParameterError("rate", rate, "must be positive and finite [Hz]")
    n = plant.n
    rhs = closed_loop_rhs(plant, controller)
    x0 = np.concatenate(
        (plant.pack_state(q0, np.zeros(n), np.zeros(n)), controller.initial_state())
    )
    count = int(math.floor(horizon * rate + 1e-9)) + 1
    times = np.linspace(0.0, (count - 1) / rate, count)
    solution = solve_ivp(
        lambda _t, x: rhs(x),
        (0.0, float(times[-1])),
        x0,
        method=method,
        rtol=rtol,
        atol=atol,
        t_eval=times,
    )
    if not solution.success:
        raise RuntimeError(f"the closed loop's integration failed: {solution.message}")
    return np.asarray(solution.t), np.asarray(solution.y.T)


@dataclass(frozen=True)
class AlongRun:
    """dV/dt against −W + the named terms along a trajectory (:func:`along_run`).

    Every array has one entry per state. ``V*_dot`` is the derivative along the right-hand
    side at each state; ``V2_dot_trajectory`` the central difference of V₂ along the states.

    Attributes:
        times: (N,). [s]
        terms: the :class:`LyapunovTerms` per state, as arrays of (N,).
        V1_dot: dV₁/dt. [W]
        V2_dot: dV₂/dt. [W]
        V2_dot_trajectory: np.gradient of V₂ over the times (N,). [W]
        complete: whether the law is the complete-argument one (no item-1 term).
        rest: the rest (q*, z*) V is centred at (item 2), or ``None`` (the paper's origin).
        path: whether the law has a reference path (its terms join the identities,
            :mod:`rled_control.analysis.lyapunov_path`; they are 0 from T* on).
        shaping: whether the law has a velocity shaping (its terms join the identities,
            :mod:`rled_control.analysis.lyapunov_shaping`).
    """

    times: Array
    terms: dict[str, Array]
    V1_dot: Array
    V2_dot: Array
    V2_dot_trajectory: Array
    complete: bool
    rest: tuple[Array, Array] | None = None
    path: bool = False
    shaping: bool = False

    def pull_minimum(self, fraction: float = 0.25) -> float:
        """Min of (24)'s ratio over the last ``fraction`` of the states (``nan``: none)."""
        tail = self.terms["pull_ratio"][int((1.0 - fraction) * self.times.size) :]
        finite = tail[np.isfinite(tail)]
        return float(np.min(finite)) if finite.size else math.nan

    @property
    def scale(self) -> float:
        """The residuals' reference, max |W₂| along the run [W]."""
        return max(float(np.max(np.abs(self.terms["W2"]))), np.finfo(float).tiny)

    def residual(self, *names: str, function: str = "V2") -> float:
        """Max |dV/dt − (−W + the named terms)| / max |W₂|, for V₁ or V₂."""
        if function == "V2":
            gap = self.V2_dot + self.terms["W2"]
        else:
            gap = self.V1_dot + self.terms["W1"]
        for name in names:
            gap = gap - self.terms[name]
        return float(np.max(np.abs(gap))) / self.scale

    def size(self, name: str) -> float:
        """Max |term| / max |W₂|."""
        return float(np.max(np.abs(self.terms[name]))) / self.scale

    def reverses(self, name: str) -> int:
        """States where W₂ > 0 but the term exceeds it: −W₂ + term > 0 (it turns V₂ up)."""
        W2, term = self.terms["W2"], self.terms[name]
        return int(np.count_nonzero((W2 > 0.0) & (term > W2)))

    @property
    def V2_terms(self) -> tuple[str, ...]:
        """The named terms of dV₂/dt (module docstring; with a path, its terms too)."""
        terms: tuple[str, ...] = (
            "gain_weight",
            "rate_approximation",
            "stops",
            "voltage_limit",
            "actuator_cross",
        )
        terms = terms + (*PATH_TERMS, "path_current") if self.path else terms
        return terms + SHAPING_TERMS if self.shaping else terms

    @property
    def V1_terms(self) -> tuple[str, ...]:
        """The named terms of dV₁/dt (with a path, its terms but path_current too)."""
        terms: tuple[str, ...] = ("gain_weight", "current_coupling", "stops")
        terms = terms + PATH_TERMS if self.path else terms
        return terms + SHAPING_TERMS[:1] if self.shaping else terms

    @property
    def trajectory_agreement(self) -> float:
        """Max |ΔV₂/Δt along the states − dV₂/dt| / max |W₂| (inner states only)."""
        inner = slice(1, -1)
        gap = self.V2_dot_trajectory[inner] - self.V2_dot[inner]
        return float(np.max(np.abs(gap))) / self.scale if gap.size else 0.0

    def format(self) -> str:
        """The check as text (``rled-control check --along-run``)."""
        law = (
            "the complete-argument torque law (torque_adaptation: complete)"
            if self.complete
            else "the paper's law (13)"
        )
        if self.rest is not None:
            law += (
                f"; V centred at the rest q* = {np.round(self.rest[0], 4).tolist()}, "
                f"z* = −K_I⁻¹g(q*) = {np.round(self.rest[1], 4).tolist()} (item 2)"
            )
        lines = [
            f"Lyapunov check along the run: {self.times.size} states over "
            f"[{self.times[0]:.3g}, {self.times[-1]:.3g}] s, {law}.",
            "  dV/dt: the derivative of V along the closed-loop right-hand side at each state; "
            "the central difference of V₂ along the states agrees with it to "
            f"{self.trajectory_agreement:.2g} of max |W₂| (sampling error of the states).",
            f"  max |W₂| = {self.scale:.4g} W; named terms, max |term| / max |W₂|:",
            f"    item 1, derivative of V₁'s K̂_N⁻¹ weights (missing from (23)): "
            f"{self.size('gain_weight'):.3g}"
            + ("  (none: constant weights)" if self.complete else ""),
            f"    item 3, Ĩᵀ L (İ_d,used − İ_d) (İ_d with ė ≈ Ĵ q̇, missing from (42)): "
            f"{self.size('rate_approximation'):.3g}",
            f"    hard stops yᵀτ_stop: {self.size('stops'):.3g}; voltage limit "
            f"Ĩᵀ(u_applied − u): {self.size('voltage_limit'):.3g}; actuator cross terms "
            f"((37)-(40) cancel them): {self.size('actuator_cross'):.3g}",
            f"    where W₂ > 0, the item-1 term exceeds it at {self.reverses('gain_weight')} "
            f"and the item-3 term at {self.reverses('rate_approximation')} of the "
            f"{self.times.size} states",
            *_path_lines(self),
            *(
                [
                    f"    velocity shaping (DESIGN.md section 13): shaping "
                    f"{self.size('shaping'):.3g}, shaping_current "
                    f"{self.size('shaping_current'):.3g}"
                ]
                if self.shaping
                else []
            ),
            f"  residual of dV₂/dt = −W₂ as (45) states it: {self.residual():.3g}",
            f"  residual with the item-1 term: {self.residual('gain_weight'):.3g}",
            f"  residual with the item-1 and item-3 terms: "
            f"{self.residual('gain_weight', 'rate_approximation'):.3g}",
            f"  V₁ (Ĩ enters as yᵀK_N Ĩ): residual of (22) {self.residual(function='V1'):.3g}, "
            f"with its named terms {self.residual(*self.V1_terms, function='V1'):.3g}",
            f"Lyapunov residual along the run: {self.residual(*self.V2_terms):.3g}",
        ]
        complete = self.residual(*self.V2_terms) <= ARGUMENT_COMPLETE
        lines.append(
            "  (every term of dV₂/dt accounted for)"
            if complete
            else f"  (ABOVE {ARGUMENT_COMPLETE:g}: a term of dV₂/dt is not accounted for)"
        )
        if not self.complete:
            lines.append(
                "  the paper's argument is incomplete while θ̂_K adapts: the item-1 term has "
                "no sign and is not covered by its conditions"
            )
        lines.append(
            "  (24) along the run, min over its last quarter of [k_p pᵀK_N K̂_N⁻¹p + pᵀg]/"
            f"((k_p + 1)‖s‖²): {self.pull_minimum():.4g}"
            + (" (g − g(q*) centred at the rest)" if self.rest is not None else "")
            + " (a k_0 > 0 needs it positive everywhere)"
        )
        for name in ("W1", "W2"):
            intervals = negative_intervals(self.times, self.terms[name])
            total = sum(stop - start for start, stop in intervals)
            shown = ", ".join(f"[{start:.3g}, {stop:.3g}]" for start, stop in intervals[:8])
            more = f" and {len(intervals) - 8} more" if len(intervals) > 8 else ""
            label = "W₁" if name == "W1" else "W₂"
            lines.append(
                f"  {label} < 0 on {len(intervals)} intervals, {total:.3g} s in all"
                + (f": {shown}{more} s" if intervals else "")
            )
        return "\n".join(lines)


def _path_lines(run: AlongRun) -> list[str]:
    """The reference path's lines of :meth:`AlongRun.format` (none without a path)."""
    if not run.path:
        return []
    sizes = ", ".join(f"{name} {run.size(name):.3g}" for name in (*PATH_TERMS, "path_current"))
    others = tuple(name for name in run.V2_terms if name not in PATH_TERMS + ("path_current",))
    return [
        f"    reference path (DESIGN.md section 12; 0 from T* on): {sizes}",
        f"  residual with every term but the path's: {run.residual(*others):.3g}",
    ]


def negative_intervals(times: Array, values: Array) -> list[tuple[float, float]]:
    """The sample intervals [t_first, t_last] where ``values`` < 0 (consecutive samples)."""
    negative = np.asarray(values) < 0.0
    intervals: list[tuple[float, float]] = []
    start: int | None = None
    for index, flag in enumerate(negative):
        if flag and start is None:
            start = index
        if not flag and start is not None:
            intervals.append((float(times[start]), float(times[index - 1])))
            start = None
    if start is not None:
        intervals.append((float(times[start]), float(times[-1])))
    return intervals


def along_run(
    plant: RLEDPlant,
    controller: SPIDController,
    theta_J: ArrayLike,
    times: ArrayLike,
    states: ArrayLike,
    *,
    step: float = DIRECTION_STEP,
    centred_at_rest: bool = False,
    rest_configuration: ArrayLike | None = None,
) -> AlongRun:
    """Evaluate the identities of the module docstring at every state of a trajectory.

    Args:
        plant: the true plant.
        controller: the SP-ID controller that ran.
        theta_J: the true θ_J (l,). [m]
        times: (N,) increasing. [s]
        states: (N, 3n + state_size) closed-loop states (:func:`closed_loop_states`).
        step: time step of the difference along the right-hand side. [s]
        centred_at_rest: centre V at the rest (item 2, DESIGN.md section 11): z by
            z* = −K_I⁻¹ g(q*) and P by P(q) − P(q*) − g(q*)ᵀ(q − q*); only for the complete
            law (the paper's weights K_N K̂_N⁻¹ would move z* with θ̂_K).
        rest_configuration: q* (default: the true inverse kinematics of the target seeded
            at the last state's q).

    Raises:
        InvalidParameterError: shapes that do not match, fewer than 3 states, a centred
            check of the paper's law, or an unreachable target.
    """
    model = lyapunov_model(plant, controller, theta_J)
    if centred_at_rest:
        model = centred_model(model, np.asarray(states, dtype=float), rest_configuration)
    t = np.asarray(times, dtype=float)
    x = np.asarray(states, dtype=float)
    size = plant.state_size + controller.state_size
    if x.ndim != 2 or x.shape != (t.size, size) or t.size < 3:
        raise InvalidParameterError(
            "states", x.shape, f"must be (N ≥ 3, {size}) with N = len(times) = {t.size}"
        )
    rhs = closed_loop_rhs(plant, controller)
    rows = [terms_at(model, state) for state in x]
    terms = {name: np.array([getattr(row, name) for row in rows]) for name in LyapunovTerms._fields}
    V1_dot, V2_dot = np.empty(t.size), np.empty(t.size)
    weights = ((1.0, -2.0), (-8.0, -1.0), (8.0, 1.0), (-1.0, 2.0))  # (weight, offset)
    # one-sided (forward, fourth order) where the centred stencil would straddle a knot of a
    # reference path: V is C¹ but not C² in τ there (lyapunov_path.near_a_knot)
    forward = ((-25.0, 0.0), (48.0, 1.0), (-36.0, 2.0), (16.0, 3.0), (-3.0, 4.0))
    for index, state in enumerate(x):
        direction = rhs(state)
        total = np.zeros(2)
        split = plant.state_size
        one_sided = near_a_knot(controller, state[split:], 2.5 * step)
        for weight, offset in forward if one_sided else weights:
            total += weight * np.array(lyapunov_values(model, state + offset * step * direction))
        V1_dot[index], V2_dot[index] = total / (12.0 * step)
    trajectory = np.gradient(terms["V2"], t)
    rest = None
    if model.rest_q is not None and model.rest_z is not None:
        rest = (model.rest_q, model.rest_z)
    path = controller.desired_current_law.reference_path is not None
    shaping = controller.desired_current_law.velocity_shaping is not None
    return AlongRun(t, terms, V1_dot, V2_dot, trajectory, model.complete, rest, path, shaping)
