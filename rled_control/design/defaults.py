r"""Default motors, damping, SP-ID gains, saturation and barrier for any arm and target.

The rules read the nominal model the user loads (its inertias, gravity and joint limits) and
what the controller's designer has: the believed kinematics :math:`\hat h(q, \hat\theta_J)`,
:math:`\hat J` (the regressor at the initial estimate), the motor estimates
:math:`\hat L, \hat R, \hat K_E, \hat K_N`, the start and the target. They never read the
plant's true motors or true link lengths. They are *rules*, not numbers: a 2-link arm, a UR10
and a Panda get their gains from the same constants below.

**Motors** (per joint j), with :math:`G_j = \max_{\mathcal Q}|g_j|` and
:math:`\bar M_j = \max_{\mathcal Q} M_{jj}` over a seeded sample :math:`\mathcal Q` of
:data:`SAMPLE_COUNT` configurations:

.. math::

    K_{N,j} = K_{E,j} = \frac{\max(2 G_j,\ \bar M_j \ddot q_{\mathrm{nom}},\ \tau_{\min})}
        {I_{\mathrm{rated}}}, \quad R_j = R_0, \quad L_j = \tau_e R_0, \quad
    \bar u_j = 2\,(R_j I_{\mathrm{rated}} + K_{E,j}\,\omega_{\mathrm{rated},j}),

so the rated current (:data:`RATED_CURRENT`) holds twice the worst gravity torque and
accelerates the largest inertia at :data:`NOMINAL_ACCELERATION`; the supply
:math:`\bar u_j` (the plant clips u to it) holds the rated current at the rated speed, twice.
:math:`\tau_e` = 10 ms and :math:`K_D = 10 \hat R` give a current loop
:math:`\omega_c = (\hat R + K_D)/\hat L \approx 1100` 1/s; in sampled-data mode :math:`K_D`
is lowered so that :math:`h\,\omega_c \le 0.5`.

**Where the rules look.** The believed flow of :mod:`rled_control.design.flow` from the start (the
joints following the law's velocity reference :math:`-\alpha(\hat J^T s(e) + \nabla\mathcal B)`)
gives the configurations the approach passes through and where it ends; the *goal* is the
believed inverse kinematics of :math:`X_d` from that end. The gains are set for those
configurations (:math:`\mathcal P`), not for the start alone (the rule the project had before
set α from :math:`\sigma_{\min}(J(q_0))`, which made a near-singular given start stiff).

**Two limits of the law with diagonal gains.** Near the target the outer loop is
:math:`\dot q_r = -\alpha \hat J^T \hat J\, \delta q`: task direction i converges at
:math:`\alpha\sigma_i^2`, so the rates spread as :math:`\kappa^2 = (\sigma_{\max}/\sigma_{\min})^2`
(random targets in the middle half of the joint ranges have κ > 10 for 10-45 % of the
arms' targets). And the loop :math:`M\ddot q + D\dot q + (k_p + \alpha D)\hat J^T \hat J q = 0`
(D = K_v/Λ) carries the non-symmetric stiffness :math:`\alpha D \hat J^T \hat J`: with a
diagonal D on a coupled inertia it *flutters* (lightly damped or unstable oscillation,
25-60 rad/s on the arms studied) unless the velocity loop :math:`M^{-1}D` is faster than
:math:`\alpha\sigma^2` in every direction the task couples, while the diagonal D spreads
:math:`M^{-1}D` over a factor 20-200 (the arms' joint-space inertia). So α is chosen as:

.. math::

    \alpha = \min\Big(\frac{3 r}{\sigma_{\min}(\hat J(q_{goal}))^2},\
        \frac{A_{\max}}{\bar\sigma^2},\ \alpha_\zeta\Big), \qquad
    \bar\sigma = \max_{\mathcal P}\sigma_{\max}(\hat J),

with :math:`r` = :data:`INTEGRAL_RATE`, :math:`A_{\max}` = :data:`FASTEST_OUTER_RATE` and
:math:`\alpha_\zeta` the largest α for which the *design model* (:func:`mechanical_loop_modes`:
the law on the rigid arm with I = I_d, exact estimates, linearised at rest at the goal and
half-way) keeps every mode damped at least :data:`LEAST_DAMPING`.

**The loops for a given α**, with :math:`A = \alpha\bar\sigma^2` and :math:`\mu_j` the joint's
lightest effective inertia :math:`1/\max_{\mathcal P}(M^{-1})_{jj}`:

.. math::

    D_j = \min\big(c\,\bar M_j,\ \omega_c\,\mu_j,\
        5\,\hat K_{N,j} I_{\mathrm{rated}}/\omega_{\mathrm{ref}}\big),
    \quad c = 2 \max_{\mathcal P,\,i} \alpha\sigma_i^2\,
        \frac{d_i^T M d_i}{d_i^T \bar M d_i},\\
    \Lambda_j = \max(8A,\ 2 D_j/\mu_j), \quad K_{v,j} = \Lambda_j D_j, \quad
    K_{I,j} = \max(r D_j,\ 2\bar G'_j), \quad k_p = \tfrac12 \alpha \min_j D_j,

(:math:`d_i` the right singular vectors of Ĵ): the velocity loop along each task direction twice
its outer rate; each joint's own loop within the current loop; a full-speed step of the
reference answered with at most five times the rated torque (without this cap the
reference's step at t = 0 asked for 10× the rating, the supply clipped, and the solver
crawled); the filter (10) faster than the velocity loop and than Routh's bound
:math:`a < \Lambda K_v/(K_v + K_I)`; the integral spring above twice the gravity
stiffness :math:`\bar G'_j = \max_{\mathcal Q} \sum_k |\partial g_j / \partial q_k|`. The
paper's sufficient condition (20), :math:`\tfrac12 k_p c > \alpha^2 \lambda_m`, would need
:math:`k_p \sim 10^4`-:math:`10^5` N/m with these α and is not used (``rled-control check``
evaluates it, with (33) and (34), beside the exact local test).

**Saturation.** ``linear_saturation`` with γ such that the saturated reference
:math:`\|\alpha \hat J^T s\|` is at most :data:`NOMINAL_JOINT_SPEED` for every saturated s
(the largest :math:`\|\hat J^T\sigma\|` over sign vectors σ on :math:`\mathcal P`).

**Joint limits** (:func:`default_limit_avoidance`): a barrier zone of 10 % of each range (at
most 0.5 rad), whose pull at the limit is twice the largest pull the saturated task term can
exert on that joint.

**Predicted settling time**: the flow's approach time, then the design model's slowest mode
from the linear zone :math:`\sqrt m\,\gamma` down to 1 mm;
:func:`rled_control.design.from_arm.default_horizon` turns it into the default horizon.

**Adaptation rates** are proportional to the initial estimates they adapt, as in the paper
(:math:`L_R = L_E = L_N = 3` for estimates of 10-15); :math:`L_1` is the paper's.

What this does and does not give is measured by ``benchmarks/bench_generalization.py``
(table in ``benchmarks/README.md``).
**Composite kinematic term** (an extension of the paper's law, :func:`composite_gain`; on in
:func:`default_gains` unless ``composite=False``, which keeps law (12)). At rest the
believed-tip error obeys :math:`\dot\varepsilon = -Y_h L_1 Y_h^T \Gamma \varepsilon`
(DESIGN.md section 5): with a scalar Γ its rates lie between
:math:`L_1 \Gamma \lambda_{\min}(Y_h Y_h^T)` and :math:`L_1 \Gamma \lambda_{\max}(Y_h Y_h^T)`.
The rule sets the *fastest* identification rate anywhere,
:math:`\kappa = \bar L_1 \Gamma \bar\sigma_h^2` with
:math:`\bar\sigma_h^2 = \max_{\mathcal Q \cup \{q_0\}} \lambda_{\max}(Y_h Y_h^T)`, to a multiple
of the slow closed-loop rate :math:`r = \min_j K_{I,j}\Lambda_j / K_{v,j} = \min_j K_{I,j}/D_j`
(the integral rate above: 1.5 1/s by these rules, more where the gravity stiffness sets K_I;
3.1 1/s for the paper's gains):

.. math:: \Gamma = \frac{c_\Gamma\, r}{\bar L_1 \bar\sigma_h^2}, \qquad
    c_\Gamma = \text{COMPOSITE\_RATE\_RATIO} = 10.

Slower (:math:`c_\Gamma \le 1`) leaves the believed tip millimetres to centimetres off at the
end of a 10 s run; faster buys little in the well-observed directions (the slow ones are set
by :math:`\lambda_{\min}/\lambda_{\max}` of the posture: 0.015 for a Panda at its target, 2e-4
for a generated prismatic chain) and the forward-Euler update needs :math:`h\kappa < 2` (at
1 kHz, :math:`\kappa = 15`-30 1/s is far from it). :math:`c_\Gamma` was chosen under the
earlier gain rules on 7 arms (paper, ur3, ur10, panda, xarm7, z1, kinova). Re-checked under
these rules (``benchmarks/bench_composite.py --part rule``: the builder's scenarios with and
without the term, ±20 % kinematic and ±30 % actuator errors, seeds 0-2, the builder's horizon,
continuous time) on those 7 arms, on 4 held out then (UR5, the builder tests' 4-DOF chain, a
5-joint chain with rotated origins, a 6-joint chain with a prismatic joint) and on 4 nobody had
looked at (so101, finger_edu, baxter, asr_twodof; the double pendulum has no target 0.3-0.45 m
from its start), 45 runs: every one of the 40 runs that settles with Γ = 0 settles with the
rule (settling time changed by −26.5 to +0.56 s; the −26.5 s is the prismatic chain, 53.9 →
27.4 s), the final ‖e‖ is below 0.04 mm either way but for the prismatic chain (0.63 → 0.03
mm), and the final ‖ε‖ goes from 11-200 mm to at most 2.4 mm (below 0.01 mm on 28 of the 40;
the slow directions of the Panda, z1 and the generated chains leave 0.1-2.4 mm). Of the 5 runs
that do not settle within the horizon with Γ = 0, the prismatic chain's two settle with the
rule (31.5 s and 25.1 s) and finger_edu's three do not settle either way (final ‖e‖ 7.5-9.8 mm,
changed by −19 % to +11 %; ‖ε‖ below 0.0001 mm). With a camera, the rule needs the camera's
forward prediction (with a held frame the motion :math:`J\dot q\tau` looks like a kinematic
error; see :mod:`rled_control.plant.camera` for where the loop breaks).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from rled_control.arm.ik import inverse_kinematics
from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.controllers.spid.law import SPIDGains
from rled_control.design.flow import BelievedFlow, believed_flow
from rled_control.errors import InvalidParameterError, StationaryTipError
from rled_control.plant.actuators import Actuators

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
#: Barrier zone width per unit of a joint's range [-] ...
BARRIER_WIDTH_RATIO = 0.1
#: ... and at most this [rad] (revolute joints) ...
BARRIER_WIDTH_MAX = 0.5  # [rad]
#: ... and per unit of a prismatic joint's stroke [-].
PRISMATIC_BARRIER_WIDTH_RATIO = 0.25
#: Largest saturated reference speed of a prismatic joint (at most its URDF limit) [m/s].
PRISMATIC_JOINT_SPEED = 0.5  # [m/s]
#: Barrier gradient at a limit per unit of the largest task gradient |(Ĵᵀ s)_j| there [-].
BARRIER_STRENGTH_RATIO = 2.0
#: The error band a run is judged on [m].
SETTLING_TOLERANCE = 1e-3  # [m]
#: A believed flow that ends (or whose goal lies) within this many barrier widths of a joint
#: limit counts as held there: the real arm, with its inertia and integrator, goes further
#: than the kinematic flow [-].
FLOW_LIMIT_MARGIN = 1.5
#: Least damping ratio of the linearised design loop that α may give [-].
LEAST_DAMPING = 0.12
#: Fastest identification rate of the composite term, per unit of the slow rate r [-].
COMPOSITE_RATE_RATIO = 10.0
#: Number of seeded configurations the rules are evaluated on.
SAMPLE_COUNT = 64
#: Finite-difference step of the gravity stiffness [rad] or [m].
GRAVITY_STEP = 1e-5
#: σ_max(J) at or below this on the whole sample counts as a tip that does not move
#: [m/rad or m/m]: rounding leaves ~1e-16 where J is exactly zero, while any real lever arm
#: (a micrometre at least) gives 1e-6 or more.
STATIONARY_TIP = 1e-12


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
        flow_reaches_target: whether the believed flow of :mod:`rled_control.design.flow` from the
            start reaches the saturation's linear zone, ending (and its goal lying) outside
            every joint-limit barrier zone (False: it is held short, or would rest where the
            barrier balances the task pull).
        current_bandwidth: (R̂ + K_D)/L̂, the believed current loop [1/s].
        lambda_m: λ_m = max λ_max(J M Jᵀ) over the sample, of the paper's condition (20).
        composite: the composite kinematic term's rule (:func:`composite_gain`, an
            extension; its Γ is ``gains.Gamma``), ``None`` when it was switched off
            (``gains.Gamma`` = 0, the paper's law (12)).
    """

    gains: SPIDGains
    gamma: float
    limit_avoidance: LimitAvoidance | None
    goal: np.ndarray
    sigma_goal: float
    sigma_max: float
    slow_rate: float
    predicted_settling_time: float
    flow_reaches_target: bool
    current_bandwidth: float
    lambda_m: float
    composite: CompositeGain | None = None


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


def check_tip_moves(arm: ArmModel, start: np.ndarray | None = None, seed: int = 0) -> float:
    """σ̄ = max σ_max(J) over :func:`workspace_sample` (and ``start``); refuse a tip that is still.

    Returns:
        σ̄ [m/rad or m/m].

    Raises:
        StationaryTipError: σ̄ ≤ :data:`STATIONARY_TIP` (J = 0 on the whole sample: the tip
            lies on the joints' axes, or moves only off the task axes).
    """
    sample = workspace_sample(arm, seed=seed)
    if start is not None:
        sample = np.vstack([np.asarray(start, dtype=float)[None, :], sample])
    largest = max(float(np.linalg.norm(arm.jacobian(q), 2)) for q in sample)
    if not largest > STATIONARY_TIP:
        raise StationaryTipError(
            arm.tip, arm.task_axes, len(sample), largest, "a seeded workspace sample"
        )
    return largest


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


def _preview(
    arm: ArmModel,
    regressor: KinematicRegressor,
    theta: np.ndarray,
    target: np.ndarray,
    start: np.ndarray,
) -> BelievedFlow:
    """The believed flow from ``start`` under provisional gains (:mod:`rled_control.design.flow`).

    Provisional: α for the inverse-kinematics goal (the wanted value, capped by
    :data:`FASTEST_OUTER_RATE`), γ and the barrier by the rules below; the flow's path barely
    depends on α (in the saturated part the reference speed α s̄ does not depend on it).
    """
    goal = believed_goal(arm, regressor, theta, target, start)
    jacobians = [regressor.jacobian(q, theta) for q in (start, goal)]
    sigma_goal = float(np.linalg.svd(jacobians[-1], compute_uv=False)[-1])
    sigma_max = max(float(np.linalg.norm(jacobian, 2)) for jacobian in jacobians)
    alpha = min(
        OUTER_RATE_RATIO * INTEGRAL_RATE / max(sigma_goal, 1e-9) ** 2,
        FASTEST_OUTER_RATE / max(sigma_max, 1e-9) ** 2,
    )
    bound = min(
        NOMINAL_JOINT_SPEED / (alpha * _reference_gain(jacobians, arm.m)),
        float(np.min(_joint_speeds(arm) / (alpha * _joint_pull(jacobians)))),
    )
    saturation = LinearSaturation(gamma=2.0 * bound / (1.0 + SATURATION_KNEE), knee=SATURATION_KNEE)
    return believed_flow(
        regressor,
        theta,
        target,
        start,
        alpha=alpha,
        saturation=saturation,
        barrier=default_limit_avoidance(arm, jacobians, bound),
        lower=np.asarray(arm.lower_limits, dtype=float),
        upper=np.asarray(arm.upper_limits, dtype=float),
    )


def _joint_speeds(arm: ArmModel) -> np.ndarray:
    """Each joint's largest saturated reference speed [rad/s or m/s], (n,).

    NOMINAL_JOINT_SPEED (revolute) or PRISMATIC_JOINT_SPEED, at most the URDF's velocity limit.
    """
    nominal = np.array(
        [
            PRISMATIC_JOINT_SPEED if kind == "prismatic" else NOMINAL_JOINT_SPEED
            for kind in arm.joint_types
        ]
    )
    return np.minimum(nominal, np.asarray(arm.velocity_limits, dtype=float))


def _joint_pull(jacobians: list[np.ndarray]) -> np.ndarray:
    """The largest Σ_i |Ĵ_ij| over the configurations: |(Ĵᵀ s)_j| / s̄ saturated, (n,)."""
    return np.maximum(
        np.max([np.abs(jacobian).sum(axis=0) for jacobian in jacobians], axis=0), 1e-12
    )


def _near_limit(barrier: LimitAvoidance, q: np.ndarray) -> bool:
    """Whether q lies within :data:`FLOW_LIMIT_MARGIN` barrier widths of a joint limit."""
    reach = FLOW_LIMIT_MARGIN * barrier.width
    return bool(np.any(q > barrier.upper - reach) or np.any(q < barrier.lower + reach))


def _reference_gain(jacobians: list[np.ndarray], m: int) -> float:
    """Max over the configurations and sign vectors σ of ‖Ĵᵀ σ‖ (‖α Ĵᵀ s‖ / α s̄ saturated)."""
    signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * m))).reshape(m, -1).T
    return max(float(np.max(np.linalg.norm(signs @ jacobian, axis=1))) for jacobian in jacobians)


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
    composite: bool = True,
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
        composite: add the composite kinematic term, Γ by :func:`composite_gain` (an
            extension of the paper's law); ``False``: Γ = 0, law (12) as in the paper.
        seed: seed of the workspace sample.
    """
    bounds = arm_bounds(arm, seed)
    theta = np.asarray(theta_J, dtype=float)
    q0 = np.asarray(start, dtype=float)
    L_hat = np.asarray(inductance, dtype=float)
    R_hat = np.asarray(resistance, dtype=float)
    goal_vector = np.asarray(target, dtype=float)
    flow = _preview(arm, regressor, theta, goal_vector, q0)
    goal = believed_goal(arm, regressor, theta, goal_vector, flow.end)
    path = [*flow.configurations, goal]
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
    if not sigma_max > STATIONARY_TIP:  # the rules below divide by σ̄²
        raise StationaryTipError(
            arm.tip,
            arm.task_axes,
            len(path),
            sigma_max,
            "the path from q0 to the believed goal (Ĵ at the initial estimates)",
        )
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
    reference_gain = _reference_gain(jacobians, arm.m)
    saturation_bound = min(  # s̄ [m]
        NOMINAL_JOINT_SPEED / (alpha * reference_gain),
        float(np.min(_joint_speeds(arm) / (alpha * _joint_pull(jacobians)))),
    )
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
    approach = (
        flow.approach_time
        if flow.approach_time is not None
        else max(start_error - gamma, 0.0) / (alpha * saturation_bound * axis_gain)
    )
    linear = np.log(max(np.sqrt(arm.m) * gamma, SETTLING_TOLERANCE) / SETTLING_TOLERANCE)
    predicted = approach + float(linear) / max(slowest, 1e-9)
    barrier = default_limit_avoidance(arm, jacobians, saturation_bound)
    held = barrier is not None and any(_near_limit(barrier, q) for q in (flow.end, goal))
    gains = SPIDGains(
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
    )
    rule = composite_gain(arm, regressor, gains, start=q0, seed=seed) if composite else None
    if rule is not None:
        gains = dataclasses.replace(gains, Gamma=np.array(rule.Gamma))
    return DefaultGains(
        gains=gains,
        gamma=gamma,
        limit_avoidance=barrier,
        goal=goal,
        sigma_goal=sigma_goal,
        sigma_max=sigma_max,
        slow_rate=slowest,
        predicted_settling_time=predicted,
        flow_reaches_target=flow.entered_linear_zone and not held,
        current_bandwidth=current_bandwidth,
        lambda_m=bounds.lambda_m,
        composite=rule,
    )


def default_limit_avoidance(
    arm: ArmModel, jacobians: list[np.ndarray], saturation_bound: float
) -> LimitAvoidance | None:
    """The joint-limit barrier by the rule of the module docstring (``None``: no limits).

    Zone width ρ_j = :data:`BARRIER_WIDTH_RATIO` of the joint's range, at most
    :data:`BARRIER_WIDTH_MAX`, for a revolute joint, :data:`PRISMATIC_BARRIER_WIDTH_RATIO` for a
    prismatic one (short strokes: the zone is where the joint stops); strength μ_j =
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
    ratio = np.where(revolute, BARRIER_WIDTH_RATIO, PRISMATIC_BARRIER_WIDTH_RATIO)
    width = np.where(limited, ratio * np.where(limited, span, 1.0), 1.0)
    width = np.where(revolute & limited, np.minimum(width, BARRIER_WIDTH_MAX), width)
    strength = np.where(
        limited, BARRIER_STRENGTH_RATIO * saturation_bound * _joint_pull(jacobians), 0.0
    )
    return LimitAvoidance(lower=lower, upper=upper, width=width, strength=strength)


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
