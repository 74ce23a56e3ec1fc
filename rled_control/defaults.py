r"""Default actuators, damping and SP-ID gains, scaled from the nominal model by one set of rules.

The rules use only the nominal model the user loads, evaluated on a seeded sample
:math:`\mathcal Q` of :data:`SAMPLE_COUNT` configurations inside the joint limits, and the
start configuration :math:`q_0`. They are *rules*, not numbers: a 2-link arm, a UR10 and a
Panda get gains from the same constants below.

**Motors** (per joint j), with :math:`G_j = \max_{\mathcal Q}|g_j|` and
:math:`\bar M_j = \max_{\mathcal Q} M_{jj}`:

.. math::

    K_{N,j} = K_{E,j} = \frac{\max(2 G_j,\ \bar M_j \ddot q_{\mathrm{nom}},\ \tau_{\min})}
        {I_{\mathrm{rated}}}, \qquad R_j = R_0, \qquad L_j = \tau_e R_0, \qquad
    K_{D,j} = 10 \hat R_j,

so the rated current holds twice the worst gravity torque *and* accelerates the largest
inertia at :math:`\ddot q_{\mathrm{nom}}` (without the second term a vertical base joint, which
carries no gravity, gets a 0.1 N·m/A motor for a 4 kg·m² inertia and needs kA). The current
loop has the bandwidth :math:`(R + K_D)/L \approx 11/\tau_e = 275` 1/s.

**Gains.** Quasi-statically (v ≈ y/Λ, I = I_d, D = K_v/Λ), law (9)-(11) is a PI loop on the
sliding velocity :math:`y = \dot q + \alpha \hat J^T s(e)` plus a small task spring:
:math:`\tau = -k_p \hat J^T s - D y - K_I \int y`. Along one task direction of gain
:math:`j` (a singular value of J) and one joint of inertia M the closed loop is, with
:math:`a = \alpha j^2`,

.. math::

    M s^3 (s + \Lambda) + k_p j^2 s (s + \Lambda) + (K_v s + K_I (s + \Lambda))(s + a) = 0 .

Its roots, for :math:`\Lambda \to \infty` and :math:`k_p \to 0`, are :math:`-D/M` (velocity
loop), :math:`-a` (outer loop, the transposed-Jacobian reference :math:`\dot q_r =
-\alpha \hat J^T s`) and :math:`-r`, :math:`r = K_I / D` (the integral z relaxing to the
gravity torque; with gravity stiffness G and P = k_p + αD it is the slow mode
:math:`\alpha K_I j^2/(P j^2 + K_I + G)` of the cubic for Λ → ∞, which tends to
:math:`K_I \Lambda / K_v` as :math:`\alpha \to \infty`). Two facts drive the rules:

* the slowest rate is about :math:`\min(a, r)`, and weak task directions (small j) are slow,
  so α must be large where J is weak: :math:`\alpha \sigma_{\min}(J(q_0))^2 = 3 r`;
* the filter (10) makes the damping :math:`K_v v` act only below Λ; Routh's condition
  :math:`\Lambda (K_v + K_I + k_p j^2) > \Lambda K_I + a (K_v + K_I) + k_p j^2 \Lambda`, i.e.

  .. math:: a = \alpha j^2 < \Lambda K_v / (K_v + K_I),

  bounds the outer rate in the *strong* directions. (The paper's Λ = 12 allows
  :math:`\alpha \sigma_{\max}^2 < 9.5`: its robot has :math:`\sigma_{\max} \approx 0.9`, so α = 10
  is marginal and α = 20 unstable, the LSODA runs that never ended.)

Hence, with :math:`\bar\sigma = \max_{\mathcal Q \cup \{q_0\}} \sigma_{\max}(J)` and
:math:`A = \alpha \bar\sigma^2` the fastest outer rate anywhere:

.. math::

    \alpha = \frac{3 r}{\sigma_{\min}(J(q_0))^2}, \quad \Lambda = 4 A, \quad
    D_j = \frac{K_{v,j}}{\Lambda} = A \bar M_j, \quad
    K_{I,j} = \max(r D_j,\ 2 \bar G'_j), \quad k_p = \tfrac12 \alpha \min_j D_j,

with :math:`r` = :data:`INTEGRAL_RATE` and :math:`\bar G'_j = \max_{\mathcal Q} \sum_k
|\partial g_j / \partial q_k|` (the integral spring must beat the gravity stiffness). For the
scalar model these ratios give all roots with damping ratio ≥ 0.3 and the slowest at
0.95-1.0 r for every :math:`a \in [3r, A]` (:func:`scalar_loop_roots`); the fastest is
about 3 A (90-210 1/s for the arms tested, below the current loop; at 1 kHz sampled-data
h Λ ≤ 0.3 and h (R + K_D)/L ≈ 0.28, far from forward Euler's limit 2). :math:`k_p` adds to
the outer gain :math:`\alpha D_j` (at most ×1.5 on the lightest joint); a large :math:`k_p`
only slows the slow mode, so it is kept small. The paper's sufficient condition (20),
:math:`\tfrac12 k_p c > \alpha^2 \lambda_m`, would need :math:`k_p \sim 10^4`-:math:`10^5`
N/m with these α and is not used.

**Saturation.** The law has no speed limit: with ``tanh`` a 0.35 m error gave joint speeds
:math:`\alpha \sigma_{\max} |e|` of up to 8 rad/s, tens of A and kV. The default saturated function
is therefore ``linear_saturation`` with :math:`\gamma` chosen so that the saturated
reference :math:`\|\alpha \hat J^T s\| \le \alpha \sigma_{\max}(J(q_0)) \sqrt m\, \bar s`
equals :data:`NOMINAL_JOINT_SPEED` (:math:`\bar s = \gamma (1 + \kappa)/2`, κ the knee); the
linear analysis holds inside the knee.

**Adaptation rates** are proportional to the initial estimates they adapt, as in the paper
(:math:`L_R = L_E = L_N = 3` for estimates of 10-15); :math:`L_1` is the paper's.

**Composite kinematic term** (:func:`composite_gain`; not part of :func:`default_gains`, which
keeps the paper's law). At rest the believed-tip error obeys
:math:`\dot\varepsilon = -Y_h L_1 Y_h^T \Gamma \varepsilon` (DESIGN.md section 4): with a scalar
Γ its rates lie between :math:`L_1 \Gamma \lambda_{\min}(Y_h Y_h^T)` and
:math:`L_1 \Gamma \lambda_{\max}(Y_h Y_h^T)`. The rule sets the *fastest* identification
rate anywhere, :math:`\kappa = \bar L_1 \Gamma \bar\sigma_h^2` with
:math:`\bar\sigma_h^2 = \max_{\mathcal Q \cup \{q_0\}} \lambda_{\max}(Y_h Y_h^T)`, to a multiple
of the slow closed-loop rate :math:`r = \min_j K_{I,j}\Lambda_j / K_{v,j}` (the integral rate
above; 1.5 1/s by these rules, 3.1 1/s for the paper's gains):

.. math:: \Gamma = \frac{c_\Gamma\, r}{\bar L_1 \bar\sigma_h^2}, \qquad
    c_\Gamma = \text{COMPOSITE\_RATE\_RATIO} = 10.

Slower (:math:`c_\Gamma \le 1`) leaves the believed tip millimetres to centimetres off at the
end of a 10 s run; faster buys little in the well-observed directions (the slow ones are set
by :math:`\lambda_{\min}/\lambda_{\max}` of the posture: 0.015 for a Panda at its target, 2e-4
for the generated prismatic chain below) and the forward-Euler update needs :math:`h\kappa < 2`
(at 1 kHz, :math:`\kappa = 15`-30 1/s is far from it). Measured in
``benchmarks/bench_composite.py`` (10 s, continuous, ±20 % kinematic and ±30 % actuator
errors, seeds 0-2): on the 7 arms looked at while choosing :math:`c_\Gamma` and on 3 of the 4
held-out ones (UR5, the builder tests' 4-DOF chain, a 5-joint generated chain) the settling
time changes by −0.97 to +0.35 s and the final ‖ε‖ goes from 15-190 mm to at most 2.2 mm
(below 0.04 mm on 24 of the 30 runs). On the held-out 6-joint generated chain with a
prismatic joint the rule *slows* the regulation (settling 7.5 → 11.7 s on seed 0; seeds 0 and
2 not settled at 10 s): there the controller drives the prismatic joint 0.16 m beyond its
limit (Γ = 0 too) and the final posture is nearly unobservable (:math:`\lambda_{\min}/
\lambda_{\max} = 2\cdot 10^{-4}`). With a camera, the rule needs the camera's forward
prediction (with a held frame the motion :math:`J\dot q\tau` looks like a kinematic error,
and any Γ that matters breaks the loop at τ = 300 ms on the paper's case, 100 ms on a UR5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rled_control.actuators import Actuators
from rled_control.controllers.spid import SPIDGains
from rled_control.model import ArmModel

#: Rated current [A] of every default motor.
RATED_CURRENT = 5.0  # [A]
#: Smallest torque [N·m] a default motor is sized for (wrist joints with almost no load).
MINIMUM_TORQUE = 0.5  # [N·m]
#: Joint acceleration the rated current gives on the largest joint inertia [rad/s²].
NOMINAL_ACCELERATION = 20.0  # [rad/s²]
#: Default armature resistance R_0 [Ω].
RESISTANCE = 2.0  # [Ω]
#: Default electrical time constant τ_e = L/R [s].
ELECTRICAL_TIME_CONSTANT = 0.04  # [s]
#: Current-loop gain K_D per unit of R̂ [-] (K_D = 10 R̂).
CURRENT_GAIN_RATIO = 10.0
#: r = K_I / D, the rate of the integral (slowest) mode [1/s].
INTEGRAL_RATE = 1.5  # [1/s]
#: Outer rate α σ_min(J(q0))² at the start, per unit of r [-].
OUTER_RATE_RATIO = 3.0
#: Λ per unit of the fastest outer rate A = α σ̄² [-] (Routh: A < Λ K_v/(K_v + K_I)).
FILTER_RATIO = 4.0
#: Velocity-loop bandwidth D_j / M̄_j per unit of A [-].
VELOCITY_RATIO = 1.0
#: k_p per unit of α min_j D_j [-].
TASK_STIFFNESS_RATIO = 0.5
#: K_I,j ≥ this times the gravity-stiffness bound Ḡ'_j [-].
GRAVITY_STIFFNESS_MARGIN = 2.0
#: Norm of the saturated joint-velocity reference α Ĵᵀ s at the start [rad/s].
NOMINAL_JOINT_SPEED = 1.0  # [rad/s]
#: Knee κ of the default ``linear_saturation`` [-].
SATURATION_KNEE = 0.5
#: Adaptation rate of L̂, R̂, K̂_E, K̂'_N per unit of the initial estimate [-] (paper: 3 for 10-15).
ACTUATOR_RATE_RATIO = 0.25
#: Adaptation rate L_2 of θ̂_K per unit of K̂_N(0) [-] (the paper: 1 for 10-15).
TORQUE_CONSTANT_RATE_RATIO = 0.1
#: Adaptation rate L_1 of each kinematic parameter (the paper's value).
KINEMATIC_RATE = 1.0
#: True viscous damping per unit of the largest joint inertia [1/s] (B_j = 0.5 M̄_j).
DAMPING_PER_INERTIA = 0.5  # [1/s]
#: Fastest identification rate of the composite term, per unit of the slow rate r [-].
COMPOSITE_RATE_RATIO = 10.0
#: Number of seeded configurations the rules are evaluated on.
SAMPLE_COUNT = 64
#: Finite-difference step of the gravity stiffness [rad] or [m].
GRAVITY_STEP = 1e-5


@dataclass(frozen=True)
class DefaultGains:
    """SP-ID gains chosen by the documented rule, with the quantities the rule used.

    Attributes:
        gains: the controller gains (paper symbols; see :class:`SPIDGains`).
        gamma: threshold γ of the default ``linear_saturation`` [m].
        inertia_max: M̄_j (n,) [kg·m² or kg].
        sigma_start: σ_min(J(q0)) [m/rad].
        sigma_max: σ̄, the largest σ_max(J) over the sample and q0 [m/rad].
        lambda_m: λ_m = max λ_max(J M Jᵀ) over the sample, of the paper's condition (20).
    """

    gains: SPIDGains
    gamma: float
    inertia_max: np.ndarray
    sigma_start: float
    sigma_max: float
    lambda_m: float


class PositionRegressorLike(Protocol):
    """What :func:`composite_gain` needs of a kinematic regressor."""

    def Y_h(self, q: np.ndarray) -> np.ndarray:  # noqa: N802 (the paper's symbol)
        """The position regressor ∂h/∂θ at q (m, l)."""


@dataclass(frozen=True)
class CompositeGain:
    """The composite kinematic gain Γ of :func:`composite_gain`, with what the rule used.

    Attributes:
        Gamma: Γ, the same on every task axis [1/s per unit of L₁].
        integral_rate: r = min_j K_I,j Λ_j / K_v,j, the slow closed-loop rate [1/s].
        position_sigma_squared: σ̄_h² = max λ_max(Y_h Y_hᵀ) over the sample and q0 [-].
        identification_rate: κ = max L₁ · Γ · σ̄_h², the fastest identification rate [1/s].
    """

    Gamma: float
    integral_rate: float
    position_sigma_squared: float
    identification_rate: float


@dataclass(frozen=True)
class ArmBounds:
    r"""Bounds of the nominal model over the workspace sample :math:`\mathcal Q`.

    Attributes:
        inertia: M̄_j = max M_jj (n,) [kg·m² or kg].
        gravity: G_j = max |g_j| (n,) [N·m or N].
        gravity_stiffness: Ḡ'_j = max Σ_k |∂g_j/∂q_k| (n,) [N·m/rad].
        sigma_max: σ̄ = max σ_max(J) [m/rad].
        lambda_m: max λ_max(J M Jᵀ).
    """

    inertia: np.ndarray
    gravity: np.ndarray
    gravity_stiffness: np.ndarray
    sigma_max: float
    lambda_m: float


def workspace_sample(arm: ArmModel, count: int = SAMPLE_COUNT, seed: int = 0) -> np.ndarray:
    """Seeded configurations (count, n) inside the joint limits (±π where there are none)."""
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    rng = np.random.default_rng(seed)
    return rng.uniform(lower, upper, size=(count, arm.n))


def arm_bounds(arm: ArmModel, seed: int = 0) -> ArmBounds:
    """The bounds :class:`ArmBounds` over :func:`workspace_sample` (finite-difference ∂g/∂q)."""
    n = arm.n
    inertia = np.zeros(n)
    gravity = np.zeros(n)
    stiffness = np.zeros(n)
    sigma_max = 0.0
    lambda_m = 0.0
    eye = GRAVITY_STEP * np.eye(n)
    for q in workspace_sample(arm, seed=seed):
        mass = arm.mass_matrix(q)
        inertia = np.maximum(inertia, np.diag(mass))
        g = arm.gravity_torque(q)
        gravity = np.maximum(gravity, np.abs(g))
        dg = np.array([(arm.gravity_torque(q + eye[k]) - g) / GRAVITY_STEP for k in range(n)]).T
        stiffness = np.maximum(stiffness, np.abs(dg).sum(axis=1))
        jacobian = arm.jacobian(q)
        sigma_max = max(sigma_max, float(np.linalg.norm(jacobian, 2)))
        lambda_m = max(lambda_m, float(np.linalg.eigvalsh(jacobian @ mass @ jacobian.T).max()))
    return ArmBounds(inertia, gravity, stiffness, sigma_max, lambda_m)


def gravity_torque_bound(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """G_j = max |g_j(q)| over the seeded workspace sample [N·m or N], shape (n,)."""
    sample = workspace_sample(arm, seed=seed)
    return np.asarray(np.max(np.abs([arm.gravity_torque(q) for q in sample]), axis=0))


def default_actuators(arm: ArmModel, seed: int = 0) -> Actuators:
    """Motors whose rated current holds 2 G_j and accelerates M̄_j at the nominal rate."""
    torque = np.maximum(
        2.0 * gravity_torque_bound(arm, seed),
        NOMINAL_ACCELERATION * joint_inertia_bound(arm, seed),
    )
    torque_constant = np.maximum(torque, MINIMUM_TORQUE) / RATED_CURRENT  # [N·m/A]
    resistance = np.full(arm.n, RESISTANCE)
    return Actuators(
        inductance=ELECTRICAL_TIME_CONSTANT * resistance,
        resistance=resistance,
        back_emf=torque_constant.copy(),
        torque_constant=torque_constant,
    )


def joint_inertia_bound(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """M̄_j = max M_jj(q) over the seeded workspace sample [kg·m² or kg], shape (n,)."""
    sample = workspace_sample(arm, seed=seed)
    return np.asarray(np.max([np.diag(arm.mass_matrix(q)) for q in sample], axis=0))


def default_damping(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """True viscous damping B_j = 0.5 M̄_j [N·m·s/rad], for arms whose URDF gives none."""
    return DAMPING_PER_INERTIA * joint_inertia_bound(arm, seed)


def default_gains(
    arm: ArmModel,
    *,
    start: np.ndarray,
    parameter_count: int,
    inductance: np.ndarray,
    resistance: np.ndarray,
    back_emf: np.ndarray,
    torque_constant: np.ndarray,
    saturation_constant: float = 0.5,
    seed: int = 0,
) -> DefaultGains:
    """SP-ID gains by the rules of the module docstring.

    Args:
        arm: the nominal arm.
        start: the start configuration q0 (n,), where σ_min(J) sets α.
        parameter_count: l, the number of kinematic parameters.
        inductance: L̂(0) (n,) [H].
        resistance: R̂(0) (n,) [Ω], which also sets K_D = 10 R̂.
        back_emf: K̂_E(0) (n,) [V·s/rad].
        torque_constant: K̂_N(0) = K̂'_N(0) (n,) [N·m/A].
        saturation_constant: c of property (16) (only reported through ``lambda_m``).
        seed: seed of the workspace sample.
    """
    del saturation_constant
    bounds = arm_bounds(arm, seed)
    singular = np.linalg.svd(arm.jacobian(np.asarray(start, dtype=float)), compute_uv=False)
    sigma_start = float(singular[-1])
    reference_gain = float(singular[0]) * float(np.sqrt(singular.size))  # ‖Ĵᵀ s‖/s̄ bound
    sigma_max = max(bounds.sigma_max, float(singular[0]))
    r = INTEGRAL_RATE
    alpha = OUTER_RATE_RATIO * r / sigma_start**2
    fastest = alpha * sigma_max**2
    Lambda = np.full(arm.n, FILTER_RATIO * fastest)
    damping = VELOCITY_RATIO * fastest * bounds.inertia
    K_v = Lambda * damping
    K_I = np.maximum(r * damping, GRAVITY_STIFFNESS_MARGIN * bounds.gravity_stiffness)
    k_p = TASK_STIFFNESS_RATIO * alpha * float(np.min(damping))
    rate = ACTUATOR_RATE_RATIO
    return DefaultGains(
        gains=SPIDGains(
            k_p=k_p,
            K_v=K_v,
            K_I=K_I,
            Lambda=Lambda,
            alpha=alpha,
            K_D=CURRENT_GAIN_RATIO * np.asarray(resistance, dtype=float),
            L_1=np.full(parameter_count, KINEMATIC_RATE),
            L_2=TORQUE_CONSTANT_RATE_RATIO * np.asarray(torque_constant, dtype=float),
            L_L=rate * np.asarray(inductance, dtype=float),
            L_R=rate * np.asarray(resistance, dtype=float),
            L_E=rate * np.asarray(back_emf, dtype=float),
            L_N=rate * np.asarray(torque_constant, dtype=float),
        ),
        gamma=2.0 * NOMINAL_JOINT_SPEED / (alpha * reference_gain * (1.0 + SATURATION_KNEE)),
        inertia_max=bounds.inertia,
        sigma_start=sigma_start,
        sigma_max=sigma_max,
        lambda_m=bounds.lambda_m,
    )


def composite_gain(
    arm: ArmModel,
    regressor: PositionRegressorLike,
    gains: SPIDGains,
    *,
    start: np.ndarray | None = None,
    rate_ratio: float = COMPOSITE_RATE_RATIO,
    seed: int = 0,
) -> CompositeGain:
    """Γ of the composite kinematic term by the rule of the module docstring.

    Args:
        arm: the nominal arm (its joint limits bound the workspace sample).
        regressor: its kinematic regressor (the nominal structure: Y_h only).
        gains: the other gains (K_I, Λ, K_v give the slow rate r; L₁ the adaptation gain).
        start: the start configuration q0 (n,), added to the sample.
        rate_ratio: c_Γ, the fastest identification rate per unit of r.
        seed: seed of the workspace sample.

    Raises:
        InvalidParameterError: a rate ratio that is not positive and finite.
    """
    from rled_control.errors import InvalidParameterError

    if not (np.isfinite(rate_ratio) and rate_ratio > 0.0):
        raise InvalidParameterError("rate_ratio", rate_ratio, "must be positive and finite")
    sample = workspace_sample(arm, seed=seed)
    if start is not None:
        sample = np.vstack((sample, np.asarray(start, dtype=float)[None, :]))
    sigma_squared = 0.0
    for q in sample:
        position_regressor = regressor.Y_h(q)
        sigma_squared = max(
            sigma_squared,
            float(np.linalg.eigvalsh(position_regressor @ position_regressor.T).max()),
        )
    integral_rate = float(np.min(gains.K_I * gains.Lambda / gains.K_v))
    adaptation = float(np.max(gains.L_1))
    gamma = rate_ratio * integral_rate / (adaptation * sigma_squared)
    return CompositeGain(
        Gamma=gamma,
        integral_rate=integral_rate,
        position_sigma_squared=sigma_squared,
        identification_rate=adaptation * gamma * sigma_squared,
    )


def scalar_loop_roots(
    outer_rate: float,
    integral_rate: float = INTEGRAL_RATE,
    velocity_rate: float = 1.0,
    filter_bandwidth: float = 1.0,
    task_stiffness: float = 0.0,
) -> np.ndarray:
    r"""Roots of the scalar closed loop of the module docstring (M = 1, I = I_d).

    .. math::

        s^3 (s + \Lambda) + k_p j^2 s (s + \Lambda) + (K_v s + K_I (s + \Lambda))(s + a) = 0,
        \quad K_v = \Lambda D, \ K_I = r D, \ D = \omega_v

    Args:
        outer_rate: a = α j² [1/s].
        integral_rate: r = K_I / D [1/s].
        velocity_rate: ω_v = D / M [1/s].
        filter_bandwidth: Λ [1/s].
        task_stiffness: k_p j² / M [1/s²].
    """
    damping = velocity_rate
    spring = np.polymul([1.0, 0.0, task_stiffness], [1.0, filter_bandwidth, 0.0])
    integral = np.polymul(
        [
            damping * filter_bandwidth + integral_rate * damping,
            integral_rate * damping * filter_bandwidth,
        ],
        [1.0, outer_rate],
    )
    return np.roots(np.polyadd(spring, integral))
