"""The paper's two-link arm holding an object (Liu & Poignet, section IV; DESIGN.md A1-A4).

Pinocchio's dynamics of ``robots/urdf/liu_poignet_2link.urdf`` are checked against the
textbook planar two-link formulas written out here from the paper's numbers, with link 2 and
the grasped object combined into one rigid body.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

from rled_control.arm.model import ArmModel

URDF = Path(__file__).resolve().parents[1] / "robots" / "urdf" / "liu_poignet_2link.urdf"

# The paper's numbers (section IV).
M1, M2, M_O = 17.4, 4.8, 2.0  # [kg]
L1, L2, L_O = 0.4318, 0.4318, 0.2  # [m]
L_C1, L_C2, L_CO = 0.068, 0.07, 0.1  # [m]
Q0 = math.radians(30.0)  # [rad] grasp angle
G0 = 9.81  # [m/s²], along −y of the base (A1)

# A2: uniform-rod inertias about each CoM (axis z, perpendicular to the rod).
I1 = M1 * L1**2 / 12.0  # [kg·m²]
I2 = M2 * L2**2 / 12.0
I_O = M_O * L_O**2 / 12.0

# A3: link 2 and the object as one rigid body, in link 2's frame.
M_B = M2 + M_O  # [kg]
_C2 = np.array([L_C2, 0.0])  # link 2's CoM [m]
_CO = np.array([L2 + L_CO * math.cos(Q0), L_CO * math.sin(Q0)])  # the object's CoM [m]
C_B = (M2 * _C2 + M_O * _CO) / M_B  # combined CoM [m]
# Parallel-axis theorem: inertia of the combined body about its own CoM, axis z.
I_B = I2 + M2 * float(np.sum((_C2 - C_B) ** 2)) + I_O + M_O * float(np.sum((_CO - C_B) ** 2))


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(URDF, tip="tip", task_axes="xy", gravity=(0.0, -9.81, 0.0))


def _states(count: int = 50, seed: int = 20240611) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, size=(count, 2))
    qd = rng.uniform(-3.0, 3.0, size=(count, 2))
    return list(zip(q, qd, strict=True))


def _hand_mass_matrix(q: np.ndarray) -> np.ndarray:
    """M(q) of a planar 2R arm whose second body has mass M_B, CoM C_B = (a, b), inertia I_B."""
    a, b = C_B
    k = a * math.cos(q[1]) - b * math.sin(q[1])  # e_x · R(q2) C_B
    r2 = a * a + b * b
    m11 = I1 + M1 * L_C1**2 + I_B + M_B * (L1**2 + r2 + 2.0 * L1 * k)
    m12 = I_B + M_B * (r2 + L1 * k)
    m22 = I_B + M_B * r2
    return np.array([[m11, m12], [m12, m22]])


def _hand_coriolis(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Christoffel-symbol C(q, q̇): h = ∂M12/∂q2 = ½ ∂M11/∂q2, C = [[h q̇2, h(q̇1+q̇2)], [−h q̇1, 0]]."""
    a, b = C_B
    h = M_B * L1 * (-a * math.sin(q[1]) - b * math.cos(q[1]))
    return np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])


def _hand_potential(q: np.ndarray) -> float:
    """P(q) = g0 Σ m_i y_i, the CoM heights (y up, zero at the base)."""
    a, b = C_B
    phi = q[0] + q[1]
    y1 = L_C1 * math.sin(q[0])
    y_b = L1 * math.sin(q[0]) + a * math.sin(phi) + b * math.cos(phi)
    return G0 * (M1 * y1 + M_B * y_b)


def _hand_gravity(q: np.ndarray) -> np.ndarray:
    """g(q) = ∂P/∂q of :func:`_hand_potential`."""
    a, b = C_B
    phi = q[0] + q[1]
    g2 = G0 * M_B * (a * math.cos(phi) - b * math.sin(phi))
    g1 = G0 * (M1 * L_C1 * math.cos(q[0]) + M_B * L1 * math.cos(q[0])) + g2
    return np.array([g1, g2])


def _hand_position(q: np.ndarray) -> np.ndarray:
    """X = h(q): l1 e(q1) + l2 e(q1+q2) + l_o e(q1+q2+q0), the object's far end (A3)."""
    q12 = q[0] + q[1]
    return np.array(
        [
            L1 * math.cos(q[0]) + L2 * math.cos(q12) + L_O * math.cos(q12 + Q0),
            L1 * math.sin(q[0]) + L2 * math.sin(q12) + L_O * math.sin(q12 + Q0),
        ]
    )


def test_structure(arm: ArmModel) -> None:
    """The URDF loads as a 2-DOF revolute chain joint1 → joint2 with a 2-D task (x, y)."""
    assert arm.n == 2 and arm.m == 2
    assert arm.joint_names == ("joint1", "joint2")
    assert arm.joint_types == ("revolute", "revolute")
    assert {"object", "tip", "tip_joint", "object_joint"} <= set(arm.frames())


def test_combined_link2_inertia(arm: ArmModel) -> None:
    """Pinocchio folds the object into link 2: mass, CoM and z-inertia equal the hand values."""
    inertia = arm.pinocchio_model.inertias[2]
    assert inertia.mass == pytest.approx(M_B, abs=1e-12)
    np.testing.assert_allclose(inertia.lever, [C_B[0], C_B[1], 0.0], atol=1e-12)
    assert inertia.inertia[2, 2] == pytest.approx(I_B, abs=1e-10)
    link1 = arm.pinocchio_model.inertias[1]
    assert link1.mass == pytest.approx(M1, abs=1e-12)
    np.testing.assert_allclose(link1.lever, [L_C1, 0.0, 0.0], atol=1e-12)
    assert link1.inertia[2, 2] == pytest.approx(I1, abs=1e-10)


def test_mass_matrix_matches_hand_formula(arm: ArmModel) -> None:
    """M(q) from Pinocchio (CRBA) equals the planar 2R formula on 50 random states."""
    for q, _ in _states():
        np.testing.assert_allclose(arm.mass_matrix(q), _hand_mass_matrix(q), rtol=0, atol=1e-9)


def test_coriolis_matrix_matches_christoffel_form(arm: ArmModel) -> None:
    """Pinocchio's computeCoriolisMatrix equals the Christoffel-symbol C (Property 3 form)."""
    for q, qd in _states():
        np.testing.assert_allclose(
            arm.coriolis_matrix(q, qd), _hand_coriolis(q, qd), rtol=0, atol=1e-9
        )


def test_christoffel_form_satisfies_property_3() -> None:
    """The hand C satisfies Ṁ = C + Cᵀ (so Ṁ − 2C is skew), Ṁ by central differences."""
    step = 1e-6
    for q, qd in _states(count=10):
        m_dot = (_hand_mass_matrix(q + step * qd) - _hand_mass_matrix(q - step * qd)) / (2 * step)
        c = _hand_coriolis(q, qd)
        np.testing.assert_allclose(m_dot, c + c.T, rtol=0, atol=1e-7)


def test_gravity_and_potential_match_hand_formulas(arm: ArmModel) -> None:
    """g(q) and P(q) from Pinocchio equal the hand formulas (gravity −9.81 along y)."""
    for q, _ in _states():
        np.testing.assert_allclose(arm.gravity_torque(q), _hand_gravity(q), rtol=0, atol=1e-9)
        assert arm.potential_energy(q) == pytest.approx(_hand_potential(q), abs=1e-9)


def test_hand_gravity_is_gradient_of_hand_potential() -> None:
    """The hand g(q) is ∂P/∂q of the hand P(q) (central differences)."""
    step = 1e-6
    for q, _ in _states(count=10):
        gradient = [
            (_hand_potential(q + step * e) - _hand_potential(q - step * e)) / (2 * step)
            for e in np.eye(2)
        ]
        np.testing.assert_allclose(_hand_gravity(q), gradient, rtol=0, atol=1e-6)


def test_inverse_dynamics_matches_hand_model(arm: ArmModel) -> None:
    """Forward dynamics (ABA) inverts the hand model: M q̈ + C q̇ + g = τ with hand M, C, g."""
    rng = np.random.default_rng(7)
    for q, qd in _states():
        tau = rng.uniform(-50.0, 50.0, size=2)
        qdd = arm.acceleration(q, qd, tau)
        residual = _hand_mass_matrix(q) @ qdd + _hand_coriolis(q, qd) @ qd + _hand_gravity(q)
        np.testing.assert_allclose(residual, tau, rtol=0, atol=1e-8)


def test_forward_kinematics_matches_hand_formula(arm: ArmModel) -> None:
    """X = h(q) of the tip frame equals l1 c1 + l2 c12 + l_o cos(q1+q2+q0), ... (A3, A4)."""
    for q, _ in _states():
        np.testing.assert_allclose(arm.position(q), _hand_position(q), rtol=0, atol=1e-12)
        assert arm.full_position(q)[2] == pytest.approx(0.0, abs=1e-15)


def test_inverse_kinematics_of_initial_position(arm: ArmModel) -> None:
    """X0 = (0.8, 0.32) has an IK solution with q2 > 0 (A9): closed form equals Gauss-Newton."""
    x0 = np.array([0.8, 0.32])
    # Link 2 + object as one segment from joint 2 to the tip (A4).
    tip = np.array([L2 + L_O * math.cos(Q0), L_O * math.sin(Q0)])
    reach, beta = float(np.hypot(*tip)), math.atan2(tip[1], tip[0])
    cos_phi = (x0 @ x0 - L1**2 - reach**2) / (2.0 * L1 * reach)
    assert abs(cos_phi) < 1.0, "X0 must be strictly inside the workspace"
    phi = math.acos(cos_phi)  # the elbow angle of the segment, branch phi > 0
    q2 = phi - beta
    q1 = math.atan2(x0[1], x0[0]) - math.atan2(reach * math.sin(phi), L1 + reach * math.cos(phi))
    q_closed = np.array([q1, q2])
    assert q2 > 0.0
    np.testing.assert_allclose(arm.position(q_closed), x0, rtol=0, atol=1e-12)

    solution = least_squares(
        lambda q: arm.position(q) - x0, x0=np.array([0.0, 1.0]), jac=arm.jacobian, xtol=1e-15
    )
    np.testing.assert_allclose(solution.x, q_closed, rtol=0, atol=1e-9)


def test_urdf_tip_offset_is_a4_theta_j() -> None:
    """The URDF's joint-2 and tip origins are θ_J = (l1, l2 + l_o cos q0, l_o sin q0) (A4)."""
    joints = {j.get("name"): j for j in ET.parse(URDF).getroot().iter("joint")}
    origin = {
        name: [float(v) for v in joint.find("origin").get("xyz").split()]
        for name, joint in joints.items()
    }
    np.testing.assert_allclose(origin["joint2"], [L1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        origin["tip_joint"], [L2 + L_O * math.cos(Q0), L_O * math.sin(Q0), 0.0], atol=1e-15
    )
    assert joints["tip_joint"].find("parent").get("link") == "link2"


def test_visual_model_has_one_primitive_per_visual(arm: ArmModel) -> None:
    """Every <visual> of the URDF becomes a geometry (boxes, cylinders, spheres; no meshes)."""
    root = ET.parse(URDF).getroot()
    visuals = list(root.iter("visual"))
    assert not list(root.iter("mesh"))
    geometry = arm.visual_model()
    assert geometry.ngeoms == len(visuals)
