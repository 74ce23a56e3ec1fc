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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled_control.actuators import Actuators
from rled_control.controllers.spid import KinematicRegressorLike, SPIDGains
from rled_control.ik import inverse_kinematics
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
#: Largest outer rate α σ² the rule allows anywhere on the path to the goal [1/s].
FASTEST_OUTER_RATE = 100.0  # [1/s]
#: Configurations on the straight joint-space path start → believed goal the rule reads.
PATH_POINTS = 6
#: experiment switch: velocity-loop inertia from the workspace sample instead of the path
USE_WORKSPACE_INERTIA = False
#: experiment: α as this multiple of the slow-rate α (None: the rule)
ALPHA_SCALE = None
#: experiment overrides
EXPERIMENT: dict = {}
#: Velocity-loop cap per unit of the current-loop bandwidth (R̂ + K_D)/L̂ [-].
CURRENT_TO_VELOCITY = 4.0
#: Sampled-data current loop: h (R̂ + K_D)/L̂ at most this [-].
CURRENT_STEP_FRACTION = 0.5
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


def believed_goal(
    arm: ArmModel, regressor: KinematicRegressorLike, theta_J: np.ndarray, target: np.ndarray,
    start: np.ndarray,
) -> np.ndarray:
    """Where the controller believes the target lies: h(q, θ̂_J) = X_d solved from the start.

    Inverse kinematics on the *believed* kinematics (the regressor at θ̂_J), seeded with the
    start and kept inside the joint limits; when the believed chain cannot reach X_d (it is
    too short), the closest configuration found.
    """
    theta = np.asarray(theta_J, dtype=float)
    solution = inverse_kinematics(
        arm,
        target,
        seed=start,
        attempts=8,
        tolerance=1e-6,
        position_function=lambda q: regressor.position(q, theta),
        jacobian_function=lambda q: regressor.jacobian(q, theta),
    )
    return np.asarray(solution.q, dtype=float)


def default_gains(
    arm: ArmModel,
    *,
    regressor: KinematicRegressorLike,
    theta_J: np.ndarray,
    start: np.ndarray,
    target: np.ndarray,
    inductance: np.ndarray,
    resistance: np.ndarray,
    back_emf: np.ndarray,
    torque_constant: np.ndarray,
    sample_rate: float | None = None,
    seed: int = 0,
) -> DefaultGains:
    """SP-ID gains by the rules of the module docstring.

    Args:
        arm: the nominal arm (its inertias, gravity and kinematics).
        regressor: the kinematic regressor, evaluated at the believed θ̂_J.
        theta_J: the initial estimate θ̂_J(0) (l,).
        start: the start configuration q0 (n,).
        target: X_d (m,).
        inductance: L̂(0) (n,) [H].
        resistance: R̂(0) (n,) [Ω].
        back_emf: K̂_E(0) (n,) [V·s/rad].
        torque_constant: K̂_N(0) = K̂'_N(0) (n,) [N·m/A].
        sample_rate: the digital controller's rate in sampled-data mode [Hz]; ``None`` for
            continuous time. It caps the current loop (and with it every other rate).
        seed: seed of the workspace sample.
    """
    bounds = arm_bounds(arm, seed)
    theta = np.asarray(theta_J, dtype=float)
    q0 = np.asarray(start, dtype=float)
    L_hat = np.asarray(inductance, dtype=float)
    R_hat = np.asarray(resistance, dtype=float)
    goal = believed_goal(arm, regressor, theta, np.asarray(target, dtype=float), q0)
    path = [q0 + f * (goal - q0) for f in np.linspace(0.0, 1.0, PATH_POINTS)]
    jacobians = [regressor.jacobian(q, theta) for q in path]
    masses = [arm.mass_matrix(q) for q in path]
    # current loop (R̂ + K_D)/L̂; in sampled-data mode at most CURRENT_STEP_FRACTION / h
    K_D = CURRENT_GAIN_RATIO * R_hat
    if sample_rate is not None:
        K_D = np.minimum(K_D, np.maximum(CURRENT_STEP_FRACTION * L_hat * sample_rate - R_hat, 0.1 * R_hat))
    current_bandwidth = float(np.min((R_hat + K_D) / L_hat))
    velocity_cap = current_bandwidth / CURRENT_TO_VELOCITY
    sigma_goal = float(np.linalg.svd(jacobians[-1], compute_uv=False)[-1])
    sigma_fast = max(float(np.linalg.norm(jacobian, 2)) for jacobian in jacobians)
    r = INTEGRAL_RATE
    if EXPERIMENT.get("structure", "diag") == "diag":
        alpha = min(OUTER_RATE_RATIO * r / max(sigma_goal, 1e-9) ** 2, FASTEST_OUTER_RATE / sigma_fast**2)
        if ALPHA_SCALE is not None:
            alpha = ALPHA_SCALE * alpha
        fastest = alpha * sigma_fast**2
        inertia = np.max([np.diag(mass) for mass in masses], axis=0)
        damping = VELOCITY_RATIO * fastest * inertia
        lightest = 1.0 / np.max([np.diag(np.linalg.inv(mass)) for mass in masses], axis=0)
        if EXPERIMENT.get("cap"):
            damping = np.minimum(damping, EXPERIMENT["cap"] * current_bandwidth * lightest)
    else:
        raise ValueError("structure")
    Lambda = np.full(arm.n, FILTER_RATIO * fastest)
    if EXPERIMENT.get("joint_filter"):
        Lambda = np.maximum(Lambda, EXPERIMENT["joint_filter"] * damping / lightest)
    K_v = Lambda * damping
    K_I = np.maximum(r * damping, GRAVITY_STIFFNESS_MARGIN * bounds.gravity_stiffness)
    k_p = TASK_STIFFNESS_RATIO * alpha * float(np.min(damping))
    rate = ACTUATOR_RATE_RATIO
    # ‖Ĵᵀ s‖ / s̄ for a saturated s (every |s_i| = s̄): the largest ‖Ĵᵀ σ‖ over sign vectors σ
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * arm.m))).reshape(arm.m, -1).T
    reference_gain = max(
        float(np.max(np.linalg.norm(signs @ jacobian, axis=1))) for jacobian in jacobians
    )
    return DefaultGains(
        gains=SPIDGains(
            k_p=k_p,
            K_v=K_v,
            K_I=K_I,
            Lambda=Lambda,
            alpha=alpha,
            K_D=K_D,
            L_1=np.full(regressor.l, KINEMATIC_RATE),
            L_2=TORQUE_CONSTANT_RATE_RATIO * np.asarray(torque_constant, dtype=float),
            L_L=rate * L_hat,
            L_R=rate * R_hat,
            L_E=rate * np.asarray(back_emf, dtype=float),
            L_N=rate * np.asarray(torque_constant, dtype=float),
        ),
        gamma=2.0 * NOMINAL_JOINT_SPEED / (alpha * reference_gain * (1.0 + SATURATION_KNEE)),
        inertia_max=lightest,
        sigma_start=sigma_goal,
        sigma_max=sigma_fast,
        lambda_m=bounds.lambda_m,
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
