r"""The suprema of the sufficient conditions maximised locally, and the condition (42c) on K_D.

:func:`rled_control.analysis.conditions.sufficient_conditions` estimates each supremum the paper's
conditions need by a sample maximum: a *lower bound* of the supremum, so every margin it
prints is optimistic (issue 22, item 4). :func:`refine_conditions` starts a bounded local
maximisation (SciPy's Powell method) from the :data:`STARTS` worst samples of each constant
and reports the sampled and the refined value side by side, with the conditions' margins
recomputed from the refined constants. A refined value is a larger lower bound still (a
local maximum), not the supremum.

It also evaluates the Young-type condition that covers the İ_d approximation (item 3,
docs/DESIGN.md section 11). (36) feeds forward :math:`\dot I_d` computed with
:math:`\dot e \approx \hat J\dot q`, so :math:`\dot V_2` holds
:math:`D = \tilde I^T L \hat K_N^{-1} k_p \hat J^T (s'(e)\odot(J - \hat J)\dot q)`, and
:math:`|D| \le c_3 \|\tilde I\|\|\dot q\|` with

.. math::

    c_3 = \sup \|L \hat K_N^{-1} k_p \hat J^T \operatorname{diag}(s'(e)) (J - \hat J)\|_2

over q and θ̂_J in its box (θ̂_K at its initial value, as for the other constants). Young's
inequality splits it between :math:`\tilde I^T(R + K_D)\tilde I` and the (33) part of W₁,
:math:`(\lambda_{\min}[B] - \alpha c_0)\|\dot q\|^2`; a split exists iff

.. math::

    4\,\lambda_{\min}[R + K_D]\,(\lambda_{\min}[B] - \alpha c_0) - c_3^2 > 0. \qquad (42c)

With the composite term (Γ > 0) the constant :math:`c_\Gamma` of (33c)
(:func:`rled_control.analysis.conditions.composite_cross_gain`, a supremum over q) is refined
the same way and (33c) is printed with both margins. (33c) and (42c) each spend the same
:math:`(\lambda_{\min}[B] - \alpha c_0)\|\dot q\|^2`, so for the Theorem with Γ > 0 they must
hold together, with one Young split each:

.. math::

    \lambda_{\min}[B] - \alpha c_0 - \frac{c_3^2}{4\lambda_{\min}[R + K_D]}
        - \frac{\alpha^2 c_\Gamma^2}{4 k_p} > 0, \qquad (33c + 42c)

which is printed too (it implies both; neither alone implies it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import minimize

from rled_control.analysis.conditions import (
    Condition,
    SufficientConditions,
    _box,
    _product_margin,
    _speed_bound,
    composite_condition,
    composite_cross_gain,
    dissipation_terms,
)
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from rled_control.controllers.desired_current import DesiredCurrentLaw
    from rled_control.plant import RLEDPlant

__all__ = ["STARTS", "RefinedConditions", "RefinedConstant", "refine_conditions"]

#: Local maximisations per constant, started from its worst samples.
STARTS = 3
#: Objective evaluations allowed per local maximisation.
MAX_EVALUATIONS = 400

Array = np.ndarray


@dataclass(frozen=True)
class RefinedConstant:
    """One supremum: its sample maximum and its local maximum from the worst samples.

    Attributes:
        name: the constant, e.g. ``"c_0'"``.
        meaning: what it is the supremum of.
        sampled: the sample maximum (a lower bound).
        refined: the local maximum (≥ sampled; a larger lower bound).
    """

    name: str
    meaning: str
    sampled: float
    refined: float


@dataclass(frozen=True)
class RefinedConditions:
    """The conditions with sampled and refined constants (module docstring).

    Attributes:
        constants: λ_m, c_0', β, c_3 (and c_Γ when Γ > 0), each sampled and refined.
        sampled: (20), (33), (34), (42c) from the sampled constants (and, when Γ > 0,
            (33c) and (33c + 42c)).
        refined: the same from the refined constants.
    """

    constants: tuple[RefinedConstant, ...]
    sampled: tuple[Condition, ...]
    refined: tuple[Condition, ...]

    def format(self) -> list[str]:
        """Lines for the stability report."""
        lines = [
            "  Sampled maxima are LOWER BOUNDS of the suprema the conditions need, so the "
            "sampled margins are optimistic.",
            f"  Local maximisation (Powell, from the {STARTS} worst samples of each):",
        ]
        for constant in self.constants:
            lines.append(
                f"    {constant.name:<4} {constant.meaning:<46} sampled {constant.sampled:>10.4g}"
                f"  refined {constant.refined:>10.4g}"
            )
        width = max(len(condition.statement) for condition in self.refined)
        label = max(len(condition.equation) for condition in self.refined) + 2
        lines.append("  margins, sampled → refined:")
        for before, after in zip(self.sampled, self.refined, strict=True):
            status = "holds" if after.holds else "FAILED"
            lines.append(
                f"    {'(' + after.equation + ')':<{label}} {after.statement:<{width}}  "
                f"{before.margin:>11.4g} → "
                f"{after.margin:>11.4g}  {status}"
            )
        return lines


def _maximise(
    objective: Callable[[Array], float], starts: list[Array], lower: Array, upper: Array
) -> float:
    """The largest local maximum of ``objective`` in the box from ``starts``."""
    best = -math.inf
    for start in starts:
        value = float(objective(start))
        best = max(best, value)
        if not math.isfinite(value):
            continue
        found = minimize(
            lambda x: -objective(x),
            np.clip(start, lower, upper),
            method="Powell",
            bounds=list(zip(lower, upper, strict=True)),
            options={"maxfev": MAX_EVALUATIONS, "xtol": 1e-6, "ftol": 1e-10},
        )
        if np.isfinite(found.fun):
            best = max(best, float(-found.fun))
    return best


def _worst(values: Array, count: int = STARTS) -> list[int]:
    finite = np.where(np.isfinite(values), values, -np.inf)
    order = np.argsort(finite)[::-1]
    return [int(i) for i in order[:count] if np.isfinite(finite[i])]


def refine_conditions(
    plant: RLEDPlant,
    law: DesiredCurrentLaw,
    found: SufficientConditions,
    *,
    damping_gain: ArrayLike | None,
    speed_bound: ArrayLike | None = None,
) -> RefinedConditions:
    """Maximise each supremum locally from its worst samples; (42c), (33c) (module docs).

    Args:
        plant: the true plant.
        law: the controller's step 1.
        found: the sampled conditions (with their :attr:`~SufficientConditions.values`).
        damping_gain: K_D of (36), (n,) or a scalar [V/A]; ``None`` for a law without
            SP-ID's voltage (36) (the cascades): (42c) is then left out.
        speed_bound: ω_j as for the sampled conditions (default the URDF's limits).

    Raises:
        InvalidParameterError: ``found`` keeps no sample values.
    """
    values = found.values
    if values is None:
        raise InvalidParameterError("found", found, "must keep its sample values")
    arm, regressor, saturation = plant.arm, law.regressor, law.saturation
    n, l = arm.n, regressor.l  # noqa: E741
    gains = law.gains()
    k_p, alpha = float(gains.k_p), float(gains.alpha)
    theta_K = law.initial_head[law.slices.theta_K]
    omega, _ = _speed_bound(plant, speed_bound)
    joint_lower, joint_upper = _box(arm.lower_limits, arm.upper_limits)
    if law.adapt:
        theta_lower, theta_upper = _box(law.bounds.theta_J_min, law.bounds.theta_J_max)
    else:
        theta_lower = theta_upper = law.initial_head[law.slices.theta_J]
    L_1 = gains.L_1 if gains.L_1 is not None else np.zeros(l)

    # λ_m: over q, at the sample's worst vertex (then every vertex at the optimum)
    def largest_eigenvalue(q: Array, theta: Array) -> float:
        J_hat = regressor.jacobian(q, theta)
        return float(np.linalg.eigvalsh(J_hat @ arm.mass_matrix(q) @ J_hat.T)[-1])

    lambda_refined = float(np.max(values.lambda_values))
    for index in _worst(values.lambda_values):
        vertex = values.lambda_vertices[index]

        def at_vertex(q: Array, vertex: Array = vertex) -> float:
            return largest_eigenvalue(q, vertex)

        lambda_refined = max(
            lambda_refined,
            _maximise(
                at_vertex,
                [values.configurations[index]],
                joint_lower,
                joint_upper,
            ),
        )

    # c_0' and β over (q, θ̂_J, q̇ = ω ⊙ d), d in [−1, 1]ⁿ (the whole speed box)
    lower = np.concatenate((joint_lower, theta_lower, -np.ones(n)))
    upper = np.concatenate((joint_upper, theta_upper, np.ones(n)))

    def split(x: Array) -> tuple[Array, Array, Array]:
        return x[:n], x[n : n + l], omega * x[n + l :]

    def ratios(x: Array) -> tuple[float, float]:
        q, theta, qd = split(x)
        speed2 = float(qd @ qd)
        if speed2 <= 1e-24:
            return -math.inf, -math.inf
        bounds_J = (law.bounds.theta_J_min, law.bounds.theta_J_max)
        terms = dissipation_terms(plant, law, q, qd, theta, L_1, *bounds_J)
        norm_s = float(np.linalg.norm(terms.s))
        beta = -terms.rest / (norm_s * math.sqrt(speed2)) if norm_s > 0.0 else -math.inf
        return -terms.quadratic / speed2, beta

    def point(index: int) -> Array:
        return np.concatenate(
            (values.configurations[index], values.thetas[index], values.speeds[index] / omega)
        )

    c_0q_sampled = float(np.max(values.c_0_ratios))
    beta_ratios = values.beta_ratios
    beta_sampled = float(np.nanmax(beta_ratios)) if np.any(np.isfinite(beta_ratios)) else 0.0
    c_0q = max(
        c_0q_sampled,
        _maximise(
            lambda x: ratios(x)[0],
            [point(i) for i in _worst(values.c_0_ratios)],
            lower,
            upper,
        ),
    )
    beta = max(
        beta_sampled,
        _maximise(lambda x: ratios(x)[1], [point(i) for i in _worst(beta_ratios)], lower, upper),
    )
    c_0q, beta = max(c_0q, 0.0), max(beta, 0.0)
    c_0q_sampled, beta_sampled = max(c_0q_sampled, 0.0), max(beta_sampled, 0.0)

    # c_3 of (42c) over (q, θ̂_J)
    inductance = plant.actuators.inductance

    def rate_gain(x: Array) -> float:
        q, theta = x[:n], x[n : n + l]
        J_hat = regressor.jacobian(q, theta)
        s_prime = saturation.s_prime(arm.position(q) - law.target)
        matrix = (inductance * k_p / theta_K)[:, None] * (
            J_hat.T @ (s_prime[:, None] * (arm.jacobian(q) - J_hat))
        )
        return float(np.linalg.norm(matrix, 2))

    rate_points = [
        np.concatenate((q, theta))
        for q, theta in zip(values.configurations, values.thetas, strict=True)
    ]
    rate_values = np.array([rate_gain(x) for x in rate_points])
    c_3_sampled = float(np.max(rate_values))
    c_3 = max(
        c_3_sampled,
        _maximise(
            rate_gain,
            [rate_points[i] for i in _worst(rate_values)],
            np.concatenate((joint_lower, theta_lower)),
            np.concatenate((joint_upper, theta_upper)),
        ),
    )

    # c_Γ of (33c) over q (N(q) depends on q only)
    gamma_values = values.composite_gains
    c_Gamma_sampled = c_Gamma = 0.0
    if law.composite and gamma_values is not None:
        c_Gamma_sampled = float(np.max(gamma_values))
        c_Gamma = max(
            c_Gamma_sampled,
            _maximise(
                lambda q: composite_cross_gain(plant, law, q),
                [values.configurations[i] for i in _worst(gamma_values)],
                joint_lower,
                joint_upper,
            ),
        )

    constants = found.constants
    damping_min = constants.damping_min
    electrical = (
        math.nan
        if damping_gain is None
        else float(
            np.min(plant.actuators.resistance + np.broadcast_to(np.asarray(damping_gain), (n,)))
        )
    )

    def conditions(
        lambda_m: float, c_0q_: float, beta_: float, c_3_: float, c_Gamma_: float
    ) -> tuple[Condition, ...]:
        c_0, c_1 = c_0q_ + 0.5 * beta_, 0.5 * beta_
        composite: tuple[Condition, ...] = ()
        if law.composite:
            composite = (composite_condition(k_p, alpha, damping_min, c_0, c_Gamma_),)
            if damping_gain is not None:
                composite += (
                    Condition(
                        "33c + 42c",
                        "λ_min[B] − α c_0 − c_3²/(4 λ_min[R + K_D]) − α² c_Γ²/(4 k_p) > 0",
                        damping_min
                        - alpha * c_0
                        - c_3_**2 / (4.0 * electrical)
                        - alpha**2 * c_Gamma_**2 / (4.0 * k_p),
                    ),
                )
        paper = (
            Condition(
                "20", "½ k_p ĉ − α² λ_m > 0", 0.5 * k_p * constants.c_hat - alpha**2 * lambda_m
            ),
            Condition("33", "λ_min[B] − α c_0 > 0", damping_min - alpha * c_0),
            Condition("34", "k_0 + k_0 k_p − c_1 > 0", _product_margin(constants.k_0, k_p, c_1)),
            Condition(
                "42c",
                "4 λ_min[R + K_D](λ_min[B] − α c_0) − c_3² > 0",
                4.0 * electrical * (damping_min - alpha * c_0) - c_3_**2,
            ),
        )
        return (paper if damping_gain is not None else paper[:3]) + composite

    refined: tuple[RefinedConstant, ...] = (
        RefinedConstant(
            "λ_m", "max λ_max[Ĵ M Ĵᵀ] (20)", float(np.max(values.lambda_values)), lambda_refined
        ),
        RefinedConstant("c_0'", "sup −ṡᵀĴMq̇/‖q̇‖² (25)", c_0q_sampled, c_0q),
        RefinedConstant("β", "sup −T_1/(‖s‖‖q̇‖) (25)", beta_sampled, beta),
        RefinedConstant("c_3", "sup ‖L K̂_N⁻¹ k_p Ĵᵀ diag(s')(J − Ĵ)‖ (42c)", c_3_sampled, c_3),
    )
    if law.composite:
        refined += (
            RefinedConstant(
                "c_Γ", "sup ‖Γ^½ Y_h L₁ B_s‖, composite dĴ/dt (33c)", c_Gamma_sampled, c_Gamma
            ),
        )
    return RefinedConditions(
        constants=refined,
        sampled=conditions(
            refined[0].sampled, c_0q_sampled, beta_sampled, c_3_sampled, c_Gamma_sampled
        ),
        refined=conditions(lambda_refined, c_0q, beta, c_3, c_Gamma),
    )
