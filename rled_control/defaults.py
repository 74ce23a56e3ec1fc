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
N/m with these α and is not used (``rled-control check`` evaluates it, with (33) and (34),
beside the exact local test).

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
from typing import TYPE_CHECKING

import numpy as np

from rled_control.actuators import Actuators
from rled_control.controllers.spid import SPIDGains
from rled_control.ik import inverse_kinematics
from rled_control.limit_avoidance import LimitAvoidance
from rled_control.model import ArmModel

if TYPE_CHECKING:
    from rled_control.kinematics import KinematicRegressor

#: Rated current [A] of every default motor.
RATED_CURRENT = 5.0  # [A]
#: Smallest torque [N·m] a default motor is sized for (wrist joints with almost no load).
MINIMUM_TORQUE = 0.5  # [N·m]
#: Joint acceleration the rated current gives on the largest joint inertia [rad/s²].
NOMINAL_ACCELERATION = 60.0  # [rad/s²]
#: Default armature resistance R_0 [Ω].
RESISTANCE = 2.0  # [Ω]
#: Default electrical time constant τ_e = L/R [s].
ELECTRICAL_TIME_CONSTANT = 0.01  # [s]
#: Speed [rad/s or m/s] a default motor is rated for (at most the URDF's velocity limit).
RATED_SPEED = 2.0  # [rad/s]
#: Supply voltage per unit of R I_rated + K_E ω_rated [-].
SUPPLY_MARGIN = 2.0
#: Current-loop gain K_D per unit of R̂ [-] (K_D = 10 R̂).
CURRENT_GAIN_RATIO = 10.0
#: Sampled-data current loop: h (R̂ + K_D)/L̂ at most this [-].
CURRENT_STEP_FRACTION = 0.5
#: r = K_I / D, the rate of the integral (slowest) mode [1/s].
INTEGRAL_RATE = 1.5  # [1/s]
#: Outer rate α σ_min(Ĵ(q_goal))² at the believed goal, per unit of r [-].
OUTER_RATE_RATIO = 3.0
#: Largest outer rate α σ² anywhere on the path to the goal [1/s].
FASTEST_OUTER_RATE = 100.0  # [1/s]
#: Λ per unit of the fastest outer rate A = α σ̄² [-] (Routh: A < Λ K_v/(K_v + K_I)).
FILTER_RATIO = 8.0
#: Each joint's Λ_j at least this times its own velocity-loop rate D_j / μ_j [-].
JOINT_FILTER_RATIO = 2.0
#: Velocity loop along each singular direction per unit of its outer rate [-].
VELOCITY_RATIO = 2.0
#: A joint's own velocity loop D_j / μ_j at most this fraction of the current loop [-].
VELOCITY_CAP = 1.0
#: A joint's velocity-loop answer to a full-speed step, D_j ω_ref, at most this times its
#: rated torque K̂_N I_rated [-].
TORQUE_STEP_RATIO = 5.0
#: k_p per unit of α min_j D_j [-].
TASK_STIFFNESS_RATIO = 0.5
#: K_I,j ≥ this times the gravity-stiffness bound Ḡ'_j [-].
GRAVITY_STIFFNESS_MARGIN = 2.0
#: Norm of the saturated joint-velocity reference α Ĵᵀ s on the path [rad/s].
NOMINAL_JOINT_SPEED = 2.0  # [rad/s]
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
#: Configurations on the straight joint-space path start → believed goal the rule reads.
PATH_POINTS = 6
#: Barrier zone width per unit of a joint's range [-] ...
BARRIER_WIDTH_RATIO = 0.1
#: ... and at most this [rad] (revolute joints; prismatic ones use the ratio alone).
BARRIER_WIDTH_MAX = 0.5  # [rad]
#: Barrier gradient at a limit per unit of the largest task gradient |(Ĵᵀ s)_j| there [-].
BARRIER_STRENGTH_RATIO = 2.0
#: The error band a run is judged on [m].
SETTLING_TOLERANCE = 1e-3  # [m]
#: Least damping ratio of the linearised design loop that α may give [-].
LEAST_DAMPING = 0.12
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
        limit_avoidance: the joint-limit barrier (an extension), ``None`` for an arm
            without finite limits.
        goal: the believed goal configuration q̂_d (n,) the rule evaluated [rad or m].
        sigma_goal: σ_min(Ĵ(q̂_d)) [m/rad].
        sigma_max: σ̄, the largest σ_max(Ĵ) on the path [m/rad].
        slow_rate: the decay rate of the design model's slowest mode at the goal [1/s].
        predicted_settling_time: the rule's estimate of the time to within
            :data:`SETTLING_TOLERANCE` (saturated approach, then the slowest mode) [s].
        current_bandwidth: (R̂ + K_D)/L̂, the believed current loop [1/s].
        lambda_m: λ_m = max λ_max(J M Jᵀ) over the sample, of the paper's condition (20).
    """

    gains: SPIDGains
    gamma: float
    limit_avoidance: LimitAvoidance | None
    goal: np.ndarray
    sigma_goal: float
    sigma_max: float
    slow_rate: float
    predicted_settling_time: float
    current_bandwidth: float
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
    r"""Motors whose rated current holds 2 G_j and accelerates M̄_j at the nominal rate.

    Each carries its rating (:data:`RATED_CURRENT`) and a supply voltage
    :math:`\bar u_j = m (R I_{rated} + K_{E,j} \omega_j)`, :math:`m` =
    :data:`SUPPLY_MARGIN`, :math:`\omega_j` = :data:`RATED_SPEED` or the URDF's velocity limit
    if lower: what the motor needs to hold its rated current at its rated speed, twice.
    """
    torque = np.maximum(
        2.0 * gravity_torque_bound(arm, seed),
        NOMINAL_ACCELERATION * joint_inertia_bound(arm, seed),
    )
    torque_constant = np.maximum(torque, MINIMUM_TORQUE) / RATED_CURRENT  # [N·m/A]
    resistance = np.full(arm.n, RESISTANCE)
    speed = np.minimum(RATED_SPEED, np.asarray(arm.velocity_limits, dtype=float))
    supply = SUPPLY_MARGIN * (resistance * RATED_CURRENT + torque_constant * speed)  # [V]
    return Actuators(
        inductance=ELECTRICAL_TIME_CONSTANT * resistance,
        resistance=resistance,
        back_emf=torque_constant.copy(),
        torque_constant=torque_constant,
        voltage_limit=supply,
        rated_current=np.full(arm.n, RATED_CURRENT),
    )


def joint_inertia_bound(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """M̄_j = max M_jj(q) over the seeded workspace sample [kg·m² or kg], shape (n,)."""
    sample = workspace_sample(arm, seed=seed)
    return np.asarray(np.max([np.diag(arm.mass_matrix(q)) for q in sample], axis=0))


def default_damping(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """True viscous damping B_j = 0.5 M̄_j [N·m·s/rad], for arms whose URDF gives none."""
    return DAMPING_PER_INERTIA * joint_inertia_bound(arm, seed)


def believed_goal(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta_J: np.ndarray,
    target: np.ndarray,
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


@dataclass(frozen=True)
class _GainStructure:
    """The gain rule for a given α (module docstring): D, Λ, K_v, K_I, k_p."""

    jacobians: list[np.ndarray]
    masses: list[np.ndarray]
    inertia: np.ndarray
    lightest: np.ndarray
    cap: np.ndarray
    gravity_stiffness: np.ndarray
    sigma_max: float
    sample_rate: float | None

    def gains(self, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """(K_v, K_I, Λ, k_p, D) for α."""
        fastest = alpha * self.sigma_max**2
        # D = c diag(M̄): along each singular direction d_i of Ĵ the velocity loop
        # dᵀDd / dᵀMd is VELOCITY_RATIO times its outer rate α σ_i²; capped per joint
        scale = 0.0
        for jacobian, mass in zip(self.jacobians, self.masses, strict=True):
            _, values, directions = np.linalg.svd(jacobian)
            for value, direction in zip(values, directions, strict=False):
                quotient = (direction @ mass @ direction) / (direction @ (self.inertia * direction))
                scale = max(scale, alpha * value**2 * quotient)
        damping = np.minimum(VELOCITY_RATIO * scale * self.inertia, self.cap)
        Lambda = np.maximum(FILTER_RATIO * fastest, JOINT_FILTER_RATIO * damping / self.lightest)
        if self.sample_rate is not None:  # forward Euler of (10): h Λ well inside its limit 2
            Lambda = np.minimum(Lambda, CURRENT_STEP_FRACTION * self.sample_rate)
        K_v = Lambda * damping
        K_I = np.maximum(INTEGRAL_RATE * damping, GRAVITY_STIFFNESS_MARGIN * self.gravity_stiffness)
        k_p = TASK_STIFFNESS_RATIO * alpha * float(np.min(damping))
        return K_v, K_I, Lambda, k_p, damping


def _gravity_stiffness(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """∂g/∂q (n, n) at q by forward differences."""
    g = arm.gravity_torque(q)
    eye = GRAVITY_STEP * np.eye(arm.n)
    return np.array([(arm.gravity_torque(q + eye[k]) - g) / GRAVITY_STEP for k in range(arm.n)]).T


def mechanical_loop_modes(
    mass: np.ndarray,
    jacobian: np.ndarray,
    gravity_stiffness: np.ndarray,
    *,
    alpha: float,
    k_p: float,
    K_v: np.ndarray,
    K_I: np.ndarray,
    Lambda: np.ndarray,
) -> np.ndarray:
    r"""Eigenvalues of the law (9)-(11) on the rigid arm, linearised at rest at the target.

    The design model of :func:`default_gains` (certainty equivalence: I = I_d, K̂_N = K_N,
    Ĵ = J, s'(0) = 1), in (δq, δq̇, v, z) with :math:`P = J^T J`:

    .. math::

        M \delta\ddot q = -k_p P \delta q - K_v v - K_I z - \partial_q g\, \delta q,
        \quad \dot v = -\Lambda v + \delta\dot q + \alpha P \delta q,
        \quad \dot z = \delta\dot q + \alpha P \delta q .
    """
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    P = jacobian.T @ jacobian
    zero, eye = np.zeros((n, n)), np.eye(n)
    system = np.block(
        [
            [zero, eye, zero, zero],
            [-inverse @ (k_p * P + gravity_stiffness), zero, -inverse * K_v, -inverse * K_I],
            [alpha * P, eye, -np.diag(Lambda), zero],
            [alpha * P, eye, zero, zero],
        ]
    )
    return np.linalg.eigvals(system)


def _least_damping(
    structure: _GainStructure, alpha: float, path: list[np.ndarray], stiffness: np.ndarray
) -> float:
    """Min over the path's end and middle of the design model's least damping ratio ζ.

    Eigenvalues near zero (the self-motions of a redundant arm) are left out.
    """
    K_v, K_I, Lambda, k_p, _ = structure.gains(alpha)
    worst = np.inf
    for index in (len(path) - 1, len(path) // 2):
        values = mechanical_loop_modes(
            structure.masses[index],
            structure.jacobians[index],
            stiffness[index],
            alpha=alpha,
            k_p=k_p,
            K_v=K_v,
            K_I=K_I,
            Lambda=Lambda,
        )
        magnitude = np.abs(values)
        values = values[magnitude > 1e-7 * max(float(np.max(magnitude)), 1.0)]
        worst = min(worst, float(np.min(-values.real / np.abs(values))))
    return worst


def _largest_damped_alpha(
    structure: _GainStructure, wanted: float, path: list[np.ndarray], stiffness: np.ndarray
) -> float:
    """The largest α ≤ ``wanted`` whose design model is damped at least :data:`LEAST_DAMPING`.

    Bisection on log α down to ``wanted`` / 10³; when no α there is damped enough, the one
    with the best damping on a coarse grid.
    """
    if _least_damping(structure, wanted, path, stiffness) >= LEAST_DAMPING:
        return wanted
    low, high = np.log(wanted) - np.log(1e3), np.log(wanted)
    if _least_damping(structure, float(np.exp(low)), path, stiffness) < LEAST_DAMPING:
        grid = np.linspace(low, high, 13)
        scores = [_least_damping(structure, float(np.exp(x)), path, stiffness) for x in grid]
        return float(np.exp(grid[int(np.argmax(scores))]))
    for _ in range(12):
        middle = 0.5 * (low + high)
        if _least_damping(structure, float(np.exp(middle)), path, stiffness) >= LEAST_DAMPING:
            low = middle
        else:
            high = middle
    return float(np.exp(low))


def default_gains(
    arm: ArmModel,
    *,
    regressor: KinematicRegressor,
    theta_J: np.ndarray,
    start: np.ndarray,
    target: np.ndarray,
    inductance: np.ndarray,
    resistance: np.ndarray,
    back_emf: np.ndarray,
    torque_constant: np.ndarray,
    sample_rate: float | None = None,
    rated_current: float | np.ndarray = RATED_CURRENT,
    seed: int = 0,
) -> DefaultGains:
    """SP-ID gains by the rules of the module docstring.

    Args:
        arm: the nominal arm (its inertias and gravity, and its joint limits).
        regressor: the kinematic regressor, evaluated at the believed θ̂_J.
        theta_J: the initial estimate θ̂_J(0) (l,).
        start: the start configuration q0 (n,).
        target: X_d (m,).
        inductance: L̂(0) (n,) [H].
        resistance: R̂(0) (n,) [Ω].
        back_emf: K̂_E(0) (n,) [V·s/rad].
        torque_constant: K̂_N(0) = K̂'_N(0) (n,) [N·m/A].
        sample_rate: the digital controller's rate in sampled-data mode [Hz]; ``None`` for
            continuous time. It caps the current loop, and with it every other rate.
        rated_current: the motors' stated current rating [A].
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
    # the current loop (R̂ + K_D)/L̂; sampled-data: h (R̂ + K_D)/L̂ ≤ CURRENT_STEP_FRACTION
    K_D = CURRENT_GAIN_RATIO * R_hat
    if sample_rate is not None:
        most = CURRENT_STEP_FRACTION * L_hat * sample_rate - R_hat
        K_D = np.minimum(K_D, np.maximum(most, 0.1 * R_hat))
    current_bandwidth = float(np.min((R_hat + K_D) / L_hat))
    sigma_goal = float(np.linalg.svd(jacobians[-1], compute_uv=False)[-1])
    sigma_max = max(float(np.linalg.norm(jacobian, 2)) for jacobian in jacobians)
    inertia = np.max([np.diag(mass) for mass in masses], axis=0)  # M̄_j on the path
    lightest = 1.0 / np.max([np.diag(np.linalg.inv(mass)) for mass in masses], axis=0)  # μ_j
    # a joint's own velocity loop within VELOCITY_CAP of the current loop, and its answer to a
    # full-speed step, D_j ω_ref, within TORQUE_STEP_RATIO times its rated torque
    cap = np.minimum(
        VELOCITY_CAP * current_bandwidth * lightest,
        TORQUE_STEP_RATIO
        * np.asarray(torque_constant, dtype=float)
        * rated_current
        / NOMINAL_JOINT_SPEED,
    )
    stiffness = np.array([_gravity_stiffness(arm, q) for q in path])
    structure = _GainStructure(
        jacobians=jacobians,
        masses=masses,
        inertia=inertia,
        lightest=lightest,
        cap=cap,
        gravity_stiffness=bounds.gravity_stiffness,
        sigma_max=sigma_max,
        sample_rate=sample_rate,
    )
    # α: the slowest task direction at the goal at OUTER_RATE_RATIO r, no outer rate above
    # FASTEST_OUTER_RATE, and no more than the linearised loop stays damped for
    wanted = min(
        OUTER_RATE_RATIO * INTEGRAL_RATE / max(sigma_goal, 1e-9) ** 2,
        FASTEST_OUTER_RATE / sigma_max**2,
    )
    alpha = _largest_damped_alpha(structure, wanted, path, stiffness)
    K_v, K_I, Lambda, k_p, damping = structure.gains(alpha)
    rate = ACTUATOR_RATE_RATIO
    # the saturated reference: ‖α Ĵᵀ s‖ ≤ NOMINAL_JOINT_SPEED for every |s_i| ≤ s̄, using the
    # largest ‖Ĵᵀ σ‖ over sign vectors σ on the path
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * arm.m))).reshape(arm.m, -1).T
    reference_gain = max(
        float(np.max(np.linalg.norm(signs @ jacobian, axis=1))) for jacobian in jacobians
    )
    saturation_bound = NOMINAL_JOINT_SPEED / (alpha * reference_gain)  # s̄ [m]
    gamma = 2.0 * saturation_bound / (1.0 + SATURATION_KNEE)
    # predicted settling: the saturated approach along the slowest axis at the goal, then the
    # slowest mode of the design model from the linear zone down to the tolerance
    modes = mechanical_loop_modes(
        masses[-1],
        jacobians[-1],
        stiffness[-1],
        alpha=alpha,
        k_p=k_p,
        K_v=K_v,
        K_I=K_I,
        Lambda=Lambda,
    )
    magnitude = np.abs(modes)
    decay = -modes[magnitude > 1e-7 * max(float(np.max(magnitude)), 1.0)].real
    slowest = float(np.min(decay)) if decay.size else alpha * sigma_goal**2
    axis_gain = float(np.min(np.sum(jacobians[-1] ** 2, axis=1)))  # min_i (Ĵ Ĵᵀ)_ii
    start_error = float(np.max(np.abs(regressor.position(q0, theta) - np.asarray(target))))
    approach = max(start_error - gamma, 0.0) / (alpha * saturation_bound * axis_gain)
    linear = np.log(max(np.sqrt(arm.m) * gamma, SETTLING_TOLERANCE) / SETTLING_TOLERANCE)
    predicted = approach + float(linear) / max(slowest, 1e-9)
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
        gamma=gamma,
        limit_avoidance=default_limit_avoidance(arm, jacobians, saturation_bound),
        goal=goal,
        sigma_goal=sigma_goal,
        sigma_max=sigma_max,
        slow_rate=slowest,
        predicted_settling_time=predicted,
        current_bandwidth=current_bandwidth,
        lambda_m=bounds.lambda_m,
    )


def default_limit_avoidance(
    arm: ArmModel, jacobians: list[np.ndarray], saturation_bound: float
) -> LimitAvoidance | None:
    """The joint-limit barrier by the rule of the module docstring (``None``: no limits).

    Zone width ρ_j = :data:`BARRIER_WIDTH_RATIO` of the joint's range (at most
    :data:`BARRIER_WIDTH_MAX` for a revolute joint); strength μ_j =
    :data:`BARRIER_STRENGTH_RATIO` × s̄ max Σ_i |Ĵ_ij| on the path: at the limit the barrier's
    pull is twice the largest pull the saturated task term can exert on that joint.
    """
    lower = np.asarray(arm.lower_limits, dtype=float)
    upper = np.asarray(arm.upper_limits, dtype=float)
    span = upper - lower
    limited = np.isfinite(span)
    if not np.any(limited):
        return None
    revolute = np.array([kind != "prismatic" for kind in arm.joint_types])
    width = np.where(limited, BARRIER_WIDTH_RATIO * np.where(limited, span, 1.0), 1.0)
    width = np.where(revolute & limited, np.minimum(width, BARRIER_WIDTH_MAX), width)
    pull = np.max([np.abs(jacobian).sum(axis=0) for jacobian in jacobians], axis=0)
    strength = np.where(limited, BARRIER_STRENGTH_RATIO * saturation_bound * pull, 0.0)
    return LimitAvoidance(lower=lower, upper=upper, width=width, strength=strength)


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
