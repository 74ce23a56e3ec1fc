r"""A hand-written NumPy/SciPy simulation of the paper's case 1, from the paper's equations.

The yardstick of ``bench_speed.py``: what a researcher would write for this one robot,
without the toolkit. Nothing here imports ``rled_control``; the numbers are the paper's
(Liu & Poignet, Section IV) and the project's stated assumptions (``configs/paper_case1.yaml``:
A1 the vertical x-y plane with gravity along −y, A2 uniform-rod inertias m l²/12, A5
B = diag(1, 1), A6 s(e) = tanh(e), A8 L_L = 3 I).

The robot (Fig. 2): link 1 (m₁, l₁, l_c1), link 2 (m₂, l₂, l_c2) holding the object (m_o, l_o,
l_co) at the grasp angle q₀; body 2 is link 2 and the object as one rigid body, with its
centre of mass c = (c_x, c_y) in link 2's frame. With :math:`\beta = -M_2 l_1 (c_x \sin q_2 +
c_y \cos q_2)` the planar dynamics (4) are

.. math::

    M(q)\ddot q + C(q, \dot q)\dot q + g(q) + B\dot q = K_N I, \qquad
    L\dot I + R I + K_E \dot q = u \qquad (4)-(5)

    C\dot q = (2\beta\dot q_1\dot q_2 + \beta\dot q_2^2,\; -\beta\dot q_1^2)

and the task point is the object's far end, X = h(q, θ_J) with θ_J = (l₁, a, b),
(a, b) = (l₂ + l_o cos q₀, l_o sin q₀) in link 2's frame, so that J(q, θ) q̇ = Y_J(q, q̇) θ.
The law is SP-ID, eqs. (9)-(15) and (36)-(40), with İ_d by the chain rule of (9) along the
closed loop using Ĵ q̇ for ė (the only quantity the controller cannot measure), and the
projections (14)-(15) on θ̂_J's box and θ̂_K ≥ θ_K,min. q(0) is the inverse kinematics of
X₀ = (0.8, 0.32) m with q₂ > 0.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

# ------------------------------------------------------------------ the paper's numbers
G0 = 9.81  # [m/s²] along −y (A1)
M1, M2_LINK, M_OBJECT = 17.4, 4.8, 2.0  # [kg]
L1, L2, L_OBJECT = 0.4318, 0.4318, 0.2  # [m]
LC1, LC2, LC_OBJECT = 0.068, 0.07, 0.1  # [m]
GRASP = math.radians(30.0)  # q₀ [rad]
INDUCTANCE = np.array([1.0, 1.0])  # [H]
RESISTANCE = np.array([15.0, 15.0])  # [Ω]
BACK_EMF = np.array([10.0, 8.0])  # [V·s/rad]
TORQUE_CONSTANT = np.array([10.0, 8.0])  # [N·m/A]
DAMPING = np.array([1.0, 1.0])  # [N·m·s/rad] (A5)
X0 = np.array([0.8, 0.32])  # [m]
XD = np.array([0.5, 0.55])  # [m]

# case 1's estimates: l̂₁ = l̂₂ = 0.5 m, l̂_o = 0.25 m, q̂₀ = 45°
_L2_HAT, _LO_HAT, _Q0_HAT = 0.5, 0.25, math.radians(45.0)
THETA_J0 = np.array(
    [0.5, _L2_HAT + _LO_HAT * math.cos(_Q0_HAT), _LO_HAT * math.sin(_Q0_HAT)]
)  # (l̂₁, â, b̂) [m]
THETA_K0 = np.array([15.0, 12.0])
THETA_L0 = np.array([2.5, 2.5])
THETA_R0 = np.array([10.0, 12.0])
THETA_KE0 = np.array([15.0, 10.0])
THETA_KN0 = np.array([15.0, 12.0])
THETA_J_MIN = np.array([0.1, 0.1, -0.5])
THETA_J_MAX = np.array([1.0, 1.2, 0.5])
THETA_K_MIN = 1e-3

# gains (Section IV; L_L = 3 by A8)
K_P, K_V, K_I, LAMBDA, ALPHA, K_D = 200.0, 1000.0, 260.0, 12.0, 5.0, 300.0
L_1, L_2, L_L, L_R, L_E, L_N = 1.0, 1.0, 3.0, 3.0, 3.0, 3.0


def _body_two() -> tuple[float, float, float, float]:
    """Link 2 with the object: mass, centre of mass (c_x, c_y) in link 2's frame, inertia."""
    object_centre = np.array([L2 + LC_OBJECT * math.cos(GRASP), LC_OBJECT * math.sin(GRASP)])
    link_centre = np.array([LC2, 0.0])
    mass = M2_LINK + M_OBJECT
    centre = (M2_LINK * link_centre + M_OBJECT * object_centre) / mass
    inertia = (
        M2_LINK * L2**2 / 12.0
        + M2_LINK * float(np.sum((link_centre - centre) ** 2))
        + M_OBJECT * L_OBJECT**2 / 12.0
        + M_OBJECT * float(np.sum((object_centre - centre) ** 2))
    )
    return mass, float(centre[0]), float(centre[1]), inertia


MASS_2, CX, CY, INERTIA_2 = _body_two()
INERTIA_1 = M1 * L1**2 / 12.0
TRUE_THETA_J = np.array([L1, L2 + L_OBJECT * math.cos(GRASP), L_OBJECT * math.sin(GRASP)])


def tip(q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """X = h(q, θ) [m]."""
    l1, a, b = theta
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    return np.array([l1 * c1 + a * c12 - b * s12, l1 * s1 + a * s12 + b * c12])


def initial_joints() -> np.ndarray:
    """q(0): X(0) = X₀ on the true kinematics, the branch with q₂ > 0."""
    l1, a, b = TRUE_THETA_J
    reach = math.hypot(a, b)
    offset = math.atan2(b, a)
    cosine = (X0 @ X0 - l1**2 - reach**2) / (2.0 * l1 * reach)
    elbow = math.acos(cosine)  # q₂ + offset
    q2 = elbow - offset
    if q2 <= 0.0:
        raise ValueError("the q2 > 0 branch does not reach X0")
    q1 = math.atan2(X0[1], X0[0]) - math.atan2(
        reach * math.sin(elbow), l1 + reach * math.cos(elbow)
    )
    return np.array([q1, q2])


def closed_loop(t: float, x: np.ndarray) -> np.ndarray:
    """ẋ of the state [q, q̇, I, v, z, θ̂_J, θ̂_K, θ̂_L, θ̂_R, θ̂_KE, θ̂_K'N] (23,)."""
    q, qd, current = x[0:2], x[2:4], x[4:6]
    v, z = x[6:8], x[8:10]
    theta_J = np.clip(x[10:13], THETA_J_MIN, THETA_J_MAX)  # the projection's estimate
    theta_K = np.maximum(x[13:15], THETA_K_MIN)
    theta_L, theta_R, theta_KE, theta_KN = x[15:17], x[17:19], x[19:21], x[21:23]
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    w1, w12 = qd[0], qd[0] + qd[1]

    # ---- controller: measures X (true kinematics), q, q̇, I
    X = tip(q, TRUE_THETA_J)
    e = X - XD
    s = np.tanh(e)
    s_prime = 1.0 - s * s
    l1, a, b = theta_J
    J = np.array(
        [
            [-l1 * s1 - a * s12 - b * c12, -a * s12 - b * c12],
            [l1 * c1 + a * c12 - b * s12, a * c12 - b * s12],
        ]
    )
    JTs = J.T @ s
    y = qd + ALPHA * JTs  # (11)
    v_dot = -LAMBDA * v + y  # (10)
    Y = np.array(  # J(q, θ) q̇ = Y_J(q, q̇) θ
        [[-s1 * w1, -s12 * w12, -c12 * w12], [c1 * w1, c12 * w12, -s12 * w12]]
    )
    theta_J_dot = L_1 * (Y.T @ s)  # (12)
    blocked = ((theta_J >= THETA_J_MAX) & (theta_J_dot >= 0.0)) | (
        (theta_J <= THETA_J_MIN) & (theta_J_dot <= 0.0)
    )
    theta_J_dot[blocked] = 0.0  # Φ₁ (14)
    theta_K_dot = -L_2 * qd * JTs  # (13)
    theta_K_dot[(theta_K <= THETA_K_MIN) & (theta_K_dot <= 0.0)] = 0.0  # Φ₂ (15)
    w = K_P * JTs + K_V * v + K_I * z
    I_d = -w / theta_K  # (9)
    # İ_d: d/dt Ĵ along (q̇, θ̂̇_J), and ė ≈ Ĵ q̇
    dl1, da, db = theta_J_dot
    J_dot = np.array(
        [
            [
                -l1 * c1 * w1 - a * c12 * w12 + b * s12 * w12 - dl1 * s1 - da * s12 - db * c12,
                -a * c12 * w12 + b * s12 * w12 - da * s12 - db * c12,
            ],
            [
                -l1 * s1 * w1 - a * s12 * w12 - b * c12 * w12 + dl1 * c1 + da * c12 - db * s12,
                -a * s12 * w12 - b * c12 * w12 + da * c12 - db * s12,
            ],
        ]
    )
    w_dot = K_P * (J_dot.T @ s + J.T @ (s_prime * (J @ qd))) + K_V * v_dot + K_I * y
    I_d_dot = -(w_dot + I_d * theta_K_dot) / theta_K
    I_tilde = current - I_d
    u = theta_L * I_d_dot + theta_R * I_d + theta_KE * qd - K_D * I_tilde - y * theta_KN  # (36)

    # ---- plant (4)-(5)
    beta = -MASS_2 * L1 * (CX * math.sin(q[1]) + CY * math.cos(q[1]))
    cross = CX * math.cos(q[1]) - CY * math.sin(q[1])
    m22 = INERTIA_2 + MASS_2 * (CX**2 + CY**2)
    m12 = m22 + MASS_2 * L1 * cross
    m11 = INERTIA_1 + M1 * LC1**2 + m22 + MASS_2 * (L1**2 + 2.0 * L1 * cross)
    coriolis = np.array([beta * (2.0 * qd[0] * qd[1] + qd[1] ** 2), -beta * qd[0] ** 2])
    gravity_2 = G0 * MASS_2 * (CX * c12 - CY * s12)
    gravity = np.array([G0 * (M1 * LC1 + MASS_2 * L1) * c1 + gravity_2, gravity_2])
    torque = TORQUE_CONSTANT * current - DAMPING * qd - coriolis - gravity
    determinant = m11 * m22 - m12 * m12
    qdd = np.array(
        [
            (m22 * torque[0] - m12 * torque[1]) / determinant,
            (m11 * torque[1] - m12 * torque[0]) / determinant,
        ]
    )
    current_dot = (u - RESISTANCE * current - BACK_EMF * qd) / INDUCTANCE

    return np.concatenate(
        (
            qd,
            qdd,
            current_dot,
            v_dot,
            y,
            theta_J_dot,
            theta_K_dot,
            -L_L * I_d_dot * I_tilde,  # (37)
            -L_R * I_d * I_tilde,  # (38)
            -L_E * qd * I_tilde,  # (39)
            L_N * y * I_tilde,  # (40)
        )
    )


def initial_state() -> np.ndarray:
    """x(0): at rest (q̇ = 0, I = 0), v = z = 0, the initial estimates."""
    return np.concatenate(
        (
            initial_joints(),
            np.zeros(8),
            THETA_J0,
            THETA_K0,
            THETA_L0,
            THETA_R0,
            THETA_KE0,
            THETA_KN0,
        )
    )


def simulate(horizon: float = 10.0, rtol: float = 1e-8, atol: float = 1e-10) -> np.ndarray:
    """Integrate with LSODA; the states at 1 kHz, (N, 23)."""
    times = np.linspace(0.0, horizon, int(round(horizon * 1000.0)) + 1)
    solution = integrate.solve_ivp(
        closed_loop,
        (0.0, horizon),
        initial_state(),
        method="LSODA",
        t_eval=times,
        rtol=rtol,
        atol=atol,
    )
    if not solution.success:
        raise RuntimeError(f"the reference simulation failed: {solution.message}")
    return np.asarray(solution.y.T)
