r"""SP-ID gains for any arm and target (:func:`default_gains`): the rule that joins the parts.

The rules read the nominal model the user loads (its inertias, gravity and joint limits) and
what the controller's designer has: the believed kinematics :math:`\hat h(q, \hat\theta_J)`,
:math:`\hat J` (the regressor at the initial estimate), the motor estimates
:math:`\hat L, \hat R, \hat K_E, \hat K_N`, the start and the target. They never read the
plant's true motors or true link lengths. They are *rules*, not numbers: a 2-link arm, a UR10
and a Panda get their gains from the same constants (below and in the modules named here).

**Where the rules look.** The believed flow of :mod:`rled_control.design.flow` from the start (the
joints following the law's velocity reference :math:`-\alpha(\hat J^T s(e) + \nabla\mathcal B)`)
gives the configurations the approach passes through and where it ends; the *goal* is the
believed inverse kinematics of :math:`X_d` from that end. The gains are set for those
configurations (:math:`\mathcal P`), not for the start alone (the rule the project had before
set α from :math:`\sigma_{\min}(J(q_0))`, which made a near-singular given start stiff).

**α** (the two limits of the law with diagonal gains are in :mod:`rled_control.design.loop_gains`):

.. math::

    \alpha = \min\Big(\frac{3 r}{\sigma_{\min}(\hat J(q_{goal}))^2},\
        \frac{A_{\max}}{\bar\sigma^2},\ \alpha_\zeta\Big), \qquad
    \bar\sigma = \max_{\mathcal P}\sigma_{\max}(\hat J),

with :math:`r` = :data:`~rled_control.design.loop_gains.INTEGRAL_RATE`, :math:`A_{\max}` =
:data:`~rled_control.design.loop_gains.FASTEST_OUTER_RATE` and
:math:`\alpha_\zeta` the largest α for which the *design model*
(:func:`~rled_control.design.loop_model.mechanical_loop_modes`:
the law on the rigid arm with I = I_d, exact estimates, linearised at rest at the goal and
half-way) keeps every mode damped at least :data:`~rled_control.design.loop_gains.LEAST_DAMPING`.

The loops for that α are :class:`~rled_control.design.loop_gains.GainStructure`; γ and the
joint-limit barrier are :mod:`rled_control.design.reference_limits`; Γ of the composite term is
:mod:`rled_control.design.composite`; the bounds of the nominal model are
:mod:`rled_control.design.workspace`.

**Predicted settling time**: the flow's approach time, then the design model's slowest mode
from the linear zone :math:`\sqrt m\,\gamma` down to 1 mm;
:func:`rled_control.design.from_arm.default_horizon` turns it into the default horizon.

**Adaptation rates** are proportional to the initial estimates they adapt, as in the paper
(:math:`L_R = L_E = L_N = 3` for estimates of 10-15); :math:`L_1` is the paper's.

What this does and does not give is measured by ``benchmarks/bench_generalization.py``
(table in ``benchmarks/README.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rled_control.arm.ik import inverse_kinematics
from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.controllers.spid.law import SPIDGains
from rled_control.design.composite import CompositeGain, composite_gain
from rled_control.design.flow import BelievedFlow, believed_flow
from rled_control.design.loop_gains import (
    CURRENT_GAIN_RATIO,
    CURRENT_STEP_FRACTION,
    FASTEST_OUTER_RATE,
    INTEGRAL_RATE,
    LEAST_DAMPING,
    OUTER_RATE_RATIO,
    TORQUE_STEP_RATIO,
    VELOCITY_CAP,
    GainStructure,
)
from rled_control.design.loop_model import mechanical_loop_modes
from rled_control.design.motors import RATED_CURRENT
from rled_control.design.reference_limits import (
    NOMINAL_JOINT_SPEED,
    SATURATION_KNEE,
    default_limit_avoidance,
    near_limit,
    saturation_bound,
)
from rled_control.design.workspace import STATIONARY_TIP, arm_bounds, gravity_stiffness_at
from rled_control.errors import StationaryTipError

if TYPE_CHECKING:
    from rled_control.kinematics import KinematicRegressor

__all__ = [
    "ACTUATOR_RATE_RATIO",
    "KINEMATIC_RATE",
    "SETTLING_TOLERANCE",
    "TORQUE_CONSTANT_RATE_RATIO",
    "DefaultGains",
    "believed_goal",
    "default_gains",
]

#: Adaptation rate of L̂, R̂, K̂_E, K̂'_N per unit of the initial estimate [-] (paper: 3 for 10-15).
ACTUATOR_RATE_RATIO = 0.25
#: Adaptation rate L_2 of θ̂_K per unit of K̂_N(0) [-] (the paper: 1 for 10-15).
TORQUE_CONSTANT_RATE_RATIO = 0.1
#: Adaptation rate L_1 of each kinematic parameter (the paper's value).
KINEMATIC_RATE = 1.0
#: The error band a run is judged on [m].
SETTLING_TOLERANCE = 1e-3  # [m]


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
    bound = saturation_bound(arm, jacobians, alpha)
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


def _least_damping(
    structure: GainStructure, alpha: float, path: list[np.ndarray], stiffness: np.ndarray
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
    structure: GainStructure, wanted: float, path: list[np.ndarray], stiffness: np.ndarray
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
    """SP-ID gains by the rules of the module docstring (and of the modules it names).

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
    stiffness = np.array([gravity_stiffness_at(arm, q) for q in path])
    structure = GainStructure(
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
    bound = saturation_bound(arm, jacobians, alpha)  # s̄ [m]
    gamma = 2.0 * bound / (1.0 + SATURATION_KNEE)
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
        else max(start_error - gamma, 0.0) / (alpha * bound * axis_gain)
    )
    linear = np.log(max(np.sqrt(arm.m) * gamma, SETTLING_TOLERANCE) / SETTLING_TOLERANCE)
    predicted = approach + float(linear) / max(slowest, 1e-9)
    barrier = default_limit_avoidance(arm, jacobians, bound)
    held = barrier is not None and any(near_limit(barrier, q) for q in (flow.end, goal))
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
