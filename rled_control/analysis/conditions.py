r"""The paper's sufficient stability conditions (20), (33), (34), estimated on samples.

The theorem holds when the gains satisfy

.. math::

    \tfrac12 k_p \hat c_i - \alpha^2 \lambda_m > 0 \quad (20), \qquad
    \lambda_{\min}[B] - \alpha c_0 > 0 \quad (33), \qquad
    k_0 + k_0 k_p - c_1 > 0 \quad (34),

with constants the paper asserts exist but does not give. :func:`sufficient_conditions`
estimates them by sampling the sets the paper names, and every number it returns is a
*sampled estimate* over a stated sample (:class:`ConditionSample`):

* **configurations** q: ``samples`` seeded draws, uniform inside the joint limits (±π where
  there are none);
* **kinematic estimates** θ̂_J inside their bounds. For (20), the vertices of the box: Ĵ is
  affine in θ̂_J (:math:`\hat J\dot q = Y_J\theta + Y_0`), so
  :math:`\lambda_{\max}[\hat J M \hat J^T] = \max_{\|x\|=1}\|M^{1/2}\hat J^T x\|^2` is convex in
  θ̂_J and its maximum over the box is at a vertex (all :math:`2^l` of them up to
  :data:`MAX_VERTICES`, else that many seeded ones); for (24) and (25), uniform draws. A law
  that does not adapt θ̂_J uses its one value;
* θ̂_K at its initial value: its projection set :math:`[\theta_{K,\min}, \infty)` is unbounded,
  and over it the infimum in (24) would be at most 0;
* joint speeds on the boundary of :math:`|\dot q_j| \le \omega_j`, the stated speed bound (the
  URDF's velocity limits, or the caller's);
* :math:`s = s(e)` with :math:`e = h(q) - X_d` from the true tip, :math:`\dot s = s'(e) \odot
  J(q)\dot q` with the true J.

**(20)**: :math:`\hat c = \inf_{e \ne 0} S(e)/s(e)^2` on a grid (the largest constant of (16);
1/2 for ``tanh`` and ``linear_saturation``, reached as e → 0) and
:math:`\lambda_m = \max \lambda_{\max}[\hat J M \hat J^T]`.

**(24)** defines :math:`k_0` by :math:`k_p s^T\hat J K_N \hat K_N^{-1}\hat J^T s + s^T\hat J
g(q) \ge k_0 (k_p + 1)\|s\|^2`. At a fixed (q, θ̂_J) the infimum over s ≠ 0 in the saturated
range is −∞ as soon as :math:`\hat J g \ne 0`: the gravity term is linear in s and negative
along :math:`-\hat J g`, the others quadratic. Where :math:`\hat J g = 0` it is
:math:`k_p \lambda_{\min}[\operatorname{sym}(\hat J K_N \hat K_N^{-1} \hat J^T)]/(k_p + 1)`.
Under gravity the estimate of :math:`k_0` is therefore −∞, and (34) fails for every choice of
gains: the report says so rather than printing the finite minimum of a sample.

**(25)** bounds :math:`T = s^T\hat J[B - \dot M + C]\dot q - s^T\dot{\hat J}M\dot q -
\dot s^T\hat J M\dot q \ge -c_0\|\dot q\|^2 - c_1\|s\|^2` (the α on both sides cancels), with
:math:`\dot M = C + C^T`, :math:`\dot{\hat J}` along :math:`(\dot q, \dot{\hat\theta}_J)` and
:math:`\dot{\hat\theta}_J` from (12), (14). The constants are not unique (one can trade c_0
against c_1); the split here is stated and fixed:

* :math:`T_0 = -\dot s^T\hat J M\dot q` is quadratic in q̇ with no factor s, so it can only
  go into :math:`c_0`: :math:`c_0' = \sup(-T_0/\|\dot q\|^2)^+`;
* the rest, :math:`T_1 = T - T_0`, carries a factor s and, with q̇ bounded by the speed bound
  inside C, Ṁ and :math:`\dot{\hat J}`, is bounded by :math:`\beta\|s\|\|\dot q\|`,
  :math:`\beta = \sup(-T_1/(\|s\|\|\dot q\|))^+`; Young's inequality with equal weights gives
  :math:`\tfrac12\beta(\|s\|^2 + \|\dot q\|^2)`.

So :math:`c_0 = c_0' + \beta/2` and :math:`c_1 = \beta/2`. The joint-limit barrier (an
extension of the law) is not part of the paper's conditions and is left out. With the
composite term (Γ > 0), the constants of (25) are those of law (12) (:math:`\dot{\hat\theta}_J`
in :math:`\dot{\hat J}` from :math:`L_1 Y_J^T s` alone, as in the paper), and the composite part
of :math:`\dot{\hat\theta}_J` is bounded apart by the condition (33c), reported only when
Γ > 0 (:mod:`rled_control.analysis.composite_condition`).

**Every supremum here is a sample maximum, a lower bound of the supremum the condition
needs**: the margins are optimistic. :attr:`SufficientConditions.values` keeps every sample's
value and point, from which :mod:`rled_control.analysis.condition_refinement` maximises each one
locally and reports both.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.analysis.composite_condition import composite_condition, composite_cross_gain
from rled_control.analysis.condition_values import (
    Condition,
    ConditionConstants,
    ConditionSample,
    SampleValues,
    SufficientConditions,
)
from rled_control.controllers.desired_current.law import DesiredCurrentLaw
from rled_control.controllers.parts.projection import project_kinematic
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.controllers.parts.saturation import SaturationFunction
    from rled_control.plant.rled_plant import RLEDPlant

__all__ = [
    "MAX_VERTICES",
    "SampleValues",
    "SAMPLE_COUNT",
    "Condition",
    "ConditionConstants",
    "ConditionSample",
    "DissipationTerms",
    "SufficientConditions",
    "composite_condition",
    "composite_cross_gain",
    "dissipation_terms",
    "saturation_constant",
    "sufficient_conditions",
]

#: Default number of sampled configurations (and of (24)-(25) samples).
SAMPLE_COUNT = 512
#: Most vertices of θ̂_J's box evaluated for (20) at each configuration.
MAX_VERTICES = 256
#: |Ĵ g| below this fraction of |g|·|Ĵ| counts as zero in (24) [-].
GRAVITY_ZERO = 1e-12


def saturation_constant(saturation: SaturationFunction) -> float:
    """ĉ = inf_{e≠0} S(e)/s(e)² on a log grid of |e| from 10⁻⁴ to 10² × its scale (γ or 1)."""
    scale = saturation.threshold if math.isfinite(saturation.threshold) else 1.0
    e = scale * np.logspace(-4.0, 2.0, 4001)
    e = np.concatenate((-e, e))
    s = saturation.s(e)
    ratio = saturation.S(e) / np.maximum(s * s, np.finfo(float).tiny)
    return float(np.min(ratio))


def _box(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.where(np.isfinite(lower), lower, -np.pi),
        np.where(np.isfinite(upper), upper, np.pi),
    )


def _vertices(
    lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, bool]:
    """The box's vertices (all up to MAX_VERTICES, else a seeded choice) and whether all."""
    size = lower.size
    if 2**size <= MAX_VERTICES:
        corners = np.array(list(itertools.product((0.0, 1.0), repeat=size)))
        return lower + corners * (upper - lower), True
    corners = rng.integers(0, 2, size=(MAX_VERTICES, size)).astype(float)
    return lower + corners * (upper - lower), False


def _speed_bound(plant: RLEDPlant, speed_bound: ArrayLike | None) -> tuple[np.ndarray, str]:
    n = plant.n
    if speed_bound is not None:
        bound = np.broadcast_to(np.asarray(speed_bound, dtype=float), (n,)).copy()
        source = "given"
    else:
        bound = np.asarray(plant.arm.velocity_limits, dtype=float)
        source = "URDF velocity limits"
    if not np.all(np.isfinite(bound) & (bound > 0.0)):
        missing = [
            name
            for name, value in zip(plant.arm.joint_names, bound, strict=True)
            if not (math.isfinite(value) and value > 0.0)
        ]
        raise InvalidParameterError(
            "speed_bound",
            bound.tolist(),
            f"needs a finite positive joint-speed bound for every joint; {source} give none "
            f"for {missing} (give one: speed_bound=..., --speed-bound)",
        )
    return bound, source


def sufficient_conditions(
    plant: RLEDPlant,
    law: DesiredCurrentLaw,
    *,
    speed_bound: ArrayLike | None = None,
    samples: int = SAMPLE_COUNT,
    seed: int = 0,
) -> SufficientConditions:
    """Estimate the constants and evaluate (20), (33), (34), (33c) if Γ > 0 (module docstring).

    Args:
        plant: the true plant (its M, C, g, B, K_N and J enter the constants).
        law: the controller's step 1 (its gains, estimates, bounds, saturation, target).
        speed_bound: ω_j, a scalar or (n,) [rad/s]; default the URDF's velocity limits.
        samples: number of sampled configurations.
        seed: seed of the draws.

    Raises:
        InvalidParameterError: no finite speed bound, or ``samples`` < 1.
    """
    if samples < 1:
        raise InvalidParameterError("samples", samples, "must be at least 1")
    arm, regressor = plant.arm, law.regressor
    n, l = arm.n, regressor.l  # noqa: E741
    rng = np.random.default_rng(seed)
    gains = law.gains()
    k_p, alpha = float(gains.k_p), float(gains.alpha)
    head, sl = law.initial_head, law.slices
    theta_J0, theta_K0 = head[sl.theta_J], head[sl.theta_K]
    if law.adapt:
        theta_lower, theta_upper = law.bounds.theta_J_min, law.bounds.theta_J_max
    else:
        theta_lower = theta_upper = theta_J0
    omega, source = _speed_bound(plant, speed_bound)
    joint_lower, joint_upper = _box(arm.lower_limits, arm.upper_limits)
    configurations = rng.uniform(joint_lower, joint_upper, size=(samples, n))
    unbounded = law.adapt and not (
        np.all(np.isfinite(theta_lower)) and np.all(np.isfinite(theta_upper))
    )
    if not law.adapt or unbounded:
        vertices, every = np.array([theta_J0]), not unbounded
    else:
        vertices, every = _vertices(theta_lower, theta_upper, rng)

    # (20): λ_m over configurations × vertices
    lambda_m = math.inf if unbounded else 0.0
    lambda_values = np.full(samples, math.inf if unbounded else 0.0)
    lambda_vertices = np.tile(theta_J0, (samples, 1))
    if not unbounded:
        for index, q in enumerate(configurations):
            mass = arm.mass_matrix(q)
            jacobians = np.array([regressor.jacobian(q, theta) for theta in vertices])
            products = jacobians @ mass @ np.swapaxes(jacobians, 1, 2)
            largest = np.linalg.eigvalsh(products)[:, -1]
            best = int(np.argmax(largest))
            lambda_values[index], lambda_vertices[index] = float(largest[best]), vertices[best]
            lambda_m = max(lambda_m, float(largest[best]))
    c_hat = saturation_constant(law.saturation)

    # (24) and (25) on (q, θ̂_J, q̇) samples
    torque_ratio = plant.actuators.torque_constant / theta_K0  # K_N K̂_N⁻¹
    damping = plant.damping
    k_0, gravity_samples = math.inf, 0
    c_0_quadratic, beta = 0.0, 0.0
    L_1 = gains.L_1 if gains.L_1 is not None else np.zeros(l)
    finite_lower, finite_upper = _box(theta_lower, theta_upper)
    thetas, speeds = np.empty((samples, l)), np.empty((samples, n))
    c_0_ratios, beta_ratios = np.empty(samples), np.full(samples, np.nan)
    for index, q in enumerate(configurations):
        theta = rng.uniform(finite_lower, finite_upper) if law.adapt else theta_J0
        J_hat = regressor.jacobian(q, theta)
        gravity = arm.gravity_torque(q)
        pull = J_hat @ gravity
        scale = float(np.linalg.norm(gravity) * np.linalg.norm(J_hat))
        if float(np.linalg.norm(pull)) > GRAVITY_ZERO * max(scale, 1e-300):
            gravity_samples += 1
            k_0 = -math.inf
        else:
            quadratic = J_hat @ (torque_ratio[:, None] * J_hat.T)
            smallest = float(np.linalg.eigvalsh(0.5 * (quadratic + quadratic.T))[0])
            k_0 = min(k_0, k_p * smallest / (k_p + 1.0))
        direction = rng.uniform(-1.0, 1.0, n)
        qd = omega * direction / np.max(np.abs(direction))  # on the speed box's boundary
        terms = dissipation_terms(plant, law, q, qd, theta, L_1, theta_lower, theta_upper)
        quadratic_term, rest, s = terms.quadratic, terms.rest, terms.s
        speed2 = float(qd @ qd)
        thetas[index], speeds[index] = theta, qd
        c_0_ratios[index] = -quadratic_term / speed2
        c_0_quadratic = max(c_0_quadratic, c_0_ratios[index])
        norm_s = float(np.linalg.norm(s))
        if norm_s > 0.0:
            beta_ratios[index] = -rest / (norm_s * math.sqrt(speed2))
            beta = max(beta, beta_ratios[index])
    if k_0 == math.inf:  # no sample at all (cannot happen with samples ≥ 1)
        k_0 = 0.0
    reason = (
        f"Ĵ g ≠ 0 at {gravity_samples} of {samples} samples: the gravity term of (24) is linear "
        "in s and negative along −Ĵ g, so no k_0 > 0 exists under gravity"
        if gravity_samples
        else "k_p λ_min[sym(Ĵ K_N K̂_N⁻¹ Ĵᵀ)]/(k_p + 1), the gravity term vanishing"
    )
    c_0 = c_0_quadratic + 0.5 * beta
    c_1 = 0.5 * beta
    damping_min = float(np.linalg.eigvalsh(0.5 * (damping + damping.T))[0])
    composite_gains = (
        np.array([composite_cross_gain(plant, law, q) for q in configurations])
        if law.composite
        else None
    )
    c_Gamma = 0.0 if composite_gains is None else float(np.max(composite_gains))
    constants = ConditionConstants(
        c_hat=c_hat,
        lambda_m=lambda_m,
        k_0=k_0,
        k_0_reason=reason,
        c_0_quadratic=c_0_quadratic,
        beta=beta,
        c_0=c_0,
        c_1=c_1,
        damping_min=damping_min,
        c_Gamma=c_Gamma,
    )
    conditions: tuple[Condition, ...] = (
        Condition("20", "½ k_p ĉ − α² λ_m > 0", 0.5 * k_p * c_hat - alpha**2 * lambda_m),
        Condition("33", "λ_min[B] − α c_0 > 0", damping_min - alpha * c_0),
        Condition("34", "k_0 + k_0 k_p − c_1 > 0", _product_margin(k_0, k_p, c_1)),
    )
    if law.composite:
        conditions += (composite_condition(k_p, alpha, damping_min, c_0, c_Gamma),)
    sample = ConditionSample(
        count=samples,
        seed=seed,
        joint_ranges=tuple(zip(joint_lower.tolist(), joint_upper.tolist(), strict=True)),
        theta_J_ranges=tuple(zip(_floats(theta_lower), _floats(theta_upper), strict=True)),
        vertices=int(len(vertices)),
        all_vertices=bool(every),
        theta_K=tuple(_floats(theta_K0)),
        speed_bound=tuple(_floats(omega)),
        speed_source=source,
    )
    values = SampleValues(
        configurations,
        lambda_values,
        lambda_vertices,
        thetas,
        speeds,
        c_0_ratios,
        beta_ratios,
        composite_gains,
    )
    return SufficientConditions(conditions, constants, sample, {"k_p": k_p, "alpha": alpha}, values)


class DissipationTerms(NamedTuple):
    """The terms of (25) at one sample (the α factored out).

    Attributes:
        quadratic: T_0 = −ṡᵀ Ĵ M q̇ (no factor s).
        rest: T_1 = sᵀ Ĵ (B − Ṁ + C) q̇ − sᵀ (dĴ/dt) M q̇, dĴ/dt with θ̂̇_J of law (12).
        s: s(e) at the sample (m,).
        composite: T_Γ, what the composite part of θ̂̇_J adds to −sᵀ (dĴ/dt) M q̇ (the law's
            own T_1 is ``rest + composite``; 0 when Γ = 0), bounded by (33c).
    """

    quadratic: float
    rest: float
    s: np.ndarray
    composite: float = 0.0


def dissipation_terms(
    plant: RLEDPlant,
    law: DesiredCurrentLaw,
    q: np.ndarray,
    qd: np.ndarray,
    theta: np.ndarray,
    L_1: np.ndarray,
    theta_lower: np.ndarray,
    theta_upper: np.ndarray,
) -> DissipationTerms:
    """T_0, T_1 of (25) and T_Γ of (33c) at (q, q̇, θ̂_J) (module docstring).

    T_1's θ̂̇_J is law (12)'s, projected by (14); T_Γ is the difference the law's own rate
    (the composite raw rate, projected) makes to −sᵀ (dĴ/dt) M q̇.

    Args:
        plant: the true plant (M, C, B, the true tip and J).
        law: the step-1 law (Ĵ, Y_J, dĴ/dt, s, X_d; adapts θ̂_J or not).
        q: joint positions (n,).
        qd: joint velocities (n,).
        theta: θ̂_J (l,).
        L_1: the adaptation gain of (12) (l,).
        theta_lower: θ̂_J's lower bounds (l,).
        theta_upper: θ̂_J's upper bounds (l,).
    """
    arm, regressor = plant.arm, law.regressor
    error = arm.position(q) - law.target
    s, s_prime = law.saturation.s(error), law.saturation.s_prime(error)
    J_hat = regressor.jacobian(q, theta)
    mass, coriolis = arm.mass_matrix(q), arm.coriolis_matrix(q, qd)
    mass_dot = coriolis + coriolis.T  # Ṁ = C + Cᵀ (Christoffel C, Property 3)
    raw = s @ regressor.Y(q, qd)
    theta_dot = (
        project_kinematic(theta, L_1 * raw, theta_lower, theta_upper)
        if law.adapt
        else np.zeros(regressor.l)
    )
    J_hat_dot = regressor.jacobian_dot(q, qd, theta, theta_dot)
    s_dot = s_prime * (arm.jacobian(q) @ qd)
    quadratic = -float(s_dot @ J_hat @ mass @ qd)
    rest = float(s @ J_hat @ (plant.damping - mass_dot + coriolis) @ qd - s @ J_hat_dot @ mass @ qd)
    composite = 0.0
    if law.composite:  # the composite part −Y_hᵀ Γ ε, ε = h(q, θ̂_J) − h(q) (true tip)
        epsilon = regressor.position(q, theta) - arm.position(q)
        own = project_kinematic(
            theta,
            L_1 * (raw - (law.gains().Gamma * epsilon) @ regressor.Y_h(q)),
            theta_lower,
            theta_upper,
        )
        extra = regressor.jacobian_dot(q, np.zeros_like(qd), theta, own - theta_dot)
        composite = -float(s @ extra @ mass @ qd)
    return DissipationTerms(quadratic, rest, np.asarray(s), composite)


def _product_margin(k_0: float, k_p: float, c_1: float) -> float:
    return -math.inf if k_0 == -math.inf else k_0 + k_0 * k_p - c_1


def _floats(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]
