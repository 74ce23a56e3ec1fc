"""Identities of ArmModel against Pinocchio, finite differences and the URDF it was built from."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rled_control import ArmModel
from rled_control.arm.model import UnknownRobotError, example_robot_data_urdf, find_frame_id
from rled_control.errors import (
    InvalidTaskAxesError,
    MeshNotFoundError,
    UnknownFrameError,
    UnknownJointError,
    UrdfNotFoundError,
    UrdfParseError,
)

from .arms import ARM_CASES, load_arm

ARMS = list(ARM_CASES)
SAMPLES = 8


def random_states(arm: ArmModel, seed: int, count: int = SAMPLES):
    """Seeded random (q, q̇) inside the joint limits (±π where there are none)."""
    rng = np.random.default_rng(seed)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    for _ in range(count):
        yield rng.uniform(lower, upper), rng.normal(size=arm.n)


def full_model_configuration(arm: ArmModel, full: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration of the unreduced model: chain joints from q, others locked."""
    q_full = pin.neutral(full)
    values = dict(zip(arm.joint_names, q, strict=True)) | dict(arm.locked_joints)
    for joint_id in range(1, full.njoints):
        name, joint = full.names[joint_id], full.joints[joint_id]
        if name not in values:
            continue
        if joint.nq == 2:
            q_full[joint.idx_q : joint.idx_q + 2] = (np.cos(values[name]), np.sin(values[name]))
        else:
            q_full[joint.idx_q] = values[name]
    return q_full


@pytest.mark.parametrize("case", ARMS)
def test_position_and_jacobian_match_unreduced_pinocchio(case: str) -> None:
    """h(q) and J(q) equal Pinocchio's frame placement and frame Jacobian on the full model.

    The full model keeps every joint; the locked ones are set to their lock values. This
    checks the chain extraction, the joint locking and the continuous-joint conversion.
    """
    arm = load_arm(case)
    full = pin.buildModelFromUrdf(str(arm.urdf_path))
    data = full.createData()
    frame = find_frame_id(full, arm.tip)
    chain_columns = [full.joints[full.getJointId(name)].idx_v for name in arm.joint_names]
    axes = list(arm.task_axis_indices)
    for q, _ in random_states(arm, seed=1):
        q_full = full_model_configuration(arm, full, q)
        pin.framesForwardKinematics(full, data, q_full)
        expected_position = data.oMf[frame].translation[axes]
        jacobian = pin.computeFrameJacobian(
            full, data, q_full, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(arm.position(q), expected_position, atol=1e-12)
        np.testing.assert_allclose(
            arm.jacobian(q), jacobian[np.ix_(axes, chain_columns)], atol=1e-12
        )


@pytest.mark.parametrize("case", ARMS)
def test_jacobian_is_derivative_of_position(case: str) -> None:
    """J(q) equals the central finite difference of h(q), column by column."""
    arm = load_arm(case)
    step = 1e-6
    for q, _ in random_states(arm, seed=2, count=4):
        numeric = np.column_stack(
            [
                (arm.position(q + step * e) - arm.position(q - step * e)) / (2 * step)
                for e in np.eye(arm.n)
            ]
        )
        np.testing.assert_allclose(arm.jacobian(q), numeric, atol=1e-8)


@pytest.mark.parametrize("case", ARMS)
def test_mass_matrix_symmetric_positive_definite(case: str) -> None:
    """Property 2: M(q) is symmetric and positive definite."""
    arm = load_arm(case)
    for q, _ in random_states(arm, seed=3):
        mass = arm.mass_matrix(q)
        np.testing.assert_array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 0.0


@pytest.mark.parametrize("case", ARMS)
def test_coriolis_satisfies_property_3(case: str) -> None:
    """Property 3: q̇ᵀ(Ṁ − 2C)q̇ = 0, with Ṁ = dM/dt along q̇ by central differences.

    Also Ṁ = C + Cᵀ, the stronger identity Pinocchio's factorisation satisfies.
    """
    arm = load_arm(case)
    step = 1e-6
    for q, qd in random_states(arm, seed=4):
        mass_dot = (arm.mass_matrix(q + step * qd) - arm.mass_matrix(q - step * qd)) / (2 * step)
        coriolis = arm.coriolis_matrix(q, qd)
        scale = 1.0 + np.abs(mass_dot).max()
        assert abs(qd @ (mass_dot - 2 * coriolis) @ qd) <= 1e-7 * scale * (qd @ qd)
        np.testing.assert_allclose(mass_dot, coriolis + coriolis.T, atol=1e-7 * scale)


@pytest.mark.parametrize("case", ARMS)
def test_gravity_is_gradient_of_potential(case: str) -> None:
    """g(q) = ∂P/∂q by central differences of the potential energy."""
    arm = load_arm(case)
    step = 1e-6
    for q, _ in random_states(arm, seed=5, count=4):
        numeric = np.array(
            [
                (arm.potential_energy(q + step * e) - arm.potential_energy(q - step * e))
                / (2 * step)
                for e in np.eye(arm.n)
            ]
        )
        scale = 1.0 + np.abs(numeric).max()
        np.testing.assert_allclose(arm.gravity_torque(q), numeric, atol=1e-7 * scale)


@pytest.mark.parametrize("case", ARMS)
def test_forward_dynamics_inverts_the_equation_of_motion(case: str) -> None:
    """M q̈ + C q̇ + g = τ for q̈ = acceleration(q, q̇, τ); kinetic energy = ½ q̇ᵀMq̇."""
    arm = load_arm(case)
    rng = np.random.default_rng(6)
    for q, qd in random_states(arm, seed=6, count=4):
        tau = rng.normal(size=arm.n)
        qdd = arm.acceleration(q, qd, tau)
        mass = arm.mass_matrix(q)
        residual = mass @ qdd + arm.coriolis_matrix(q, qd) @ qd + arm.gravity_torque(q) - tau
        np.testing.assert_allclose(residual, 0.0, atol=1e-8 * (1 + np.abs(tau).max()))
        assert arm.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ mass @ qd, rel=1e-10)


def test_chain_of_a_tree_keeps_only_the_arm_to_the_tip() -> None:
    """Baxter is a tree: only the seven right-arm joints remain; the rest are locked at 0."""
    arm = load_arm("baxter")
    assert arm.joint_names == tuple(
        f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
    )
    assert "left_s0" in arm.locked_joints and arm.locked_joints["left_s0"] == 0.0


def test_locked_joint_values_are_applied() -> None:
    """A chain joint named in locked_joints leaves q and moves the tip as its value says."""
    free = load_arm("ur5")
    locked = ArmModel.from_example_robot_data(
        "ur5", tip="tool0", locked_joints={"elbow_joint": 0.7}
    )
    assert locked.n == free.n - 1 and "elbow_joint" not in locked.joint_names
    q_locked = np.array([0.1, -0.4, 0.3, 0.2, -0.5])
    q_free = np.insert(q_locked, 2, 0.7)
    np.testing.assert_allclose(locked.position(q_locked), free.position(q_free), atol=1e-12)


def test_continuous_joints_are_single_angles() -> None:
    """Kinova's continuous joints take one angle: q and q + 2π give the same pose."""
    arm = load_arm("kinova")
    assert "continuous" in arm.joint_types
    assert arm.pinocchio_model.nq > arm.n == arm.pinocchio_model.nv
    q = np.linspace(-1.0, 1.0, arm.n)
    shift = np.array([2 * np.pi if t == "continuous" else 0.0 for t in arm.joint_types])
    np.testing.assert_allclose(arm.position(q + shift), arm.position(q), atol=1e-12)
    np.testing.assert_allclose(arm.from_pinocchio(arm.to_pinocchio(q)), q, atol=1e-12)


def test_free_flyer_robot_is_loaded_with_a_fixed_base() -> None:
    """so101's loader adds a free flyer; ArmModel keeps the base fixed (nv = n)."""
    arm = load_arm("so101")
    assert arm.pinocchio_model.nv == arm.n
    assert all(t in ("revolute", "continuous", "prismatic") for t in arm.joint_types)


def test_frames_list_links_and_joints() -> None:
    """frames() lists every URDF link and joint, and a joint name works as tip like its link."""
    arm = load_arm("ur5")
    frames = set(arm.frames())
    assert set(arm.urdf.links) <= frames
    assert set(arm.urdf.joints) <= frames
    by_joint = ArmModel.from_urdf(arm.urdf_path, tip="wrist_3_joint")
    by_link = ArmModel.from_urdf(arm.urdf_path, tip="wrist_3_link")
    q = np.linspace(-0.5, 0.5, by_link.n)
    np.testing.assert_allclose(by_joint.position(q), by_link.position(q), atol=1e-12)


# ------------------------------------------------------------------ errors


def test_missing_urdf_file() -> None:
    """A path that does not exist raises UrdfNotFoundError naming the path."""
    with pytest.raises(UrdfNotFoundError, match="URDF file not found: '/no/such/arm.urdf'"):
        ArmModel.from_urdf("/no/such/arm.urdf", tip="tool0")


def test_malformed_xml(tmp_path: Path) -> None:
    """Broken XML raises UrdfParseError carrying the XML parser's message and position."""
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='r'><link name='a'></robot>")
    with pytest.raises(
        UrdfParseError, match=r"malformed URDF .*broken.urdf.*mismatched tag: line 1"
    ):
        ArmModel.from_urdf(path, tip="a")


def test_invalid_urdf_structure(tmp_path: Path) -> None:
    """Well-formed XML that is no valid URDF raises UrdfParseError with Pinocchio's message."""
    path = tmp_path / "dangling.urdf"
    path.write_text(
        "<robot name='r'><link name='a'/>"
        "<joint name='j' type='revolute'><parent link='a'/><child link='missing'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "</robot>"
    )
    with pytest.raises(UrdfParseError, match=r"malformed URDF .*dangling.urdf.*Pinocchio"):
        ArmModel.from_urdf(path, tip="a")


def test_unknown_tip_lists_frames() -> None:
    """An unknown tip raises UnknownFrameError (a KeyError) listing the valid frames."""
    with pytest.raises(UnknownFrameError) as caught:
        ArmModel.from_example_robot_data("ur5", tip="gripper")
    message = str(caught.value)
    assert "tip frame 'gripper' does not exist" in message
    assert "'tool0'" in message and "'wrist_3_link'" in message
    assert isinstance(caught.value, KeyError)
    assert "tool0" in caught.value.available


@pytest.mark.parametrize(
    ("axes", "fragment"),
    [
        ("xw", "unknown axis 'w'; valid axes are 'x', 'y' and 'z'"),
        ("xx", "an axis is repeated"),
        ("", "non-empty string"),
    ],
)
def test_bad_task_axes(axes: str, fragment: str) -> None:
    """Unknown, repeated or empty task axes raise InvalidTaskAxesError saying what is valid."""
    with pytest.raises(InvalidTaskAxesError, match=fragment):
        ArmModel.from_example_robot_data("ur5", tip="tool0", task_axes=axes)


def test_more_task_axes_than_joints() -> None:
    """M > n raises InvalidTaskAxesError naming the joints of the chain."""
    with pytest.raises(
        InvalidTaskAxesError, match=r"3 task axes but the chain to 'link2' has only 2"
    ):
        ArmModel.from_example_robot_data("double_pendulum", tip="link2", task_axes="xyz")


def test_unknown_locked_joint() -> None:
    """A locked joint that is not in the model raises UnknownJointError listing the joints."""
    with pytest.raises(
        UnknownJointError, match=r"locked joint 'finger' does not exist.*'elbow_joint'"
    ):
        ArmModel.from_example_robot_data("ur5", tip="tool0", locked_joints={"finger": 0.0})


def test_unknown_example_robot() -> None:
    """An unknown example-robot-data name lists the names that exist."""
    with pytest.raises(UnknownRobotError, match=r"no URDF robot named 'ur7'.*'ur5'"):
        ArmModel.from_example_robot_data("ur7", tip="tool0")


def test_unresolvable_mesh_still_loads_dynamics(tmp_path: Path) -> None:
    """With package_dirs that do not hold the meshes, dynamics work; visual_model names the dirs."""
    urdf_path, package_dir = example_robot_data_urdf("ur5")
    wrong_dir = tmp_path / "elsewhere"
    wrong_dir.mkdir()
    arm = ArmModel.from_urdf(urdf_path, tip="tool0", package_dirs=[wrong_dir])
    q = np.zeros(arm.n)
    assert np.isfinite(arm.mass_matrix(q)).all()
    with pytest.raises(MeshNotFoundError) as caught:
        arm.visual_model()
    assert "package://example-robot-data/robots/ur_description/meshes/ur5/visual" in str(
        caught.value
    )
    assert str(wrong_dir) in str(caught.value)
    good = ArmModel.from_urdf(urdf_path, tip="tool0", package_dirs=[package_dir])
    assert good.visual_model().ngeoms > 0


@pytest.mark.parametrize("case", ARMS)
def test_velocity_and_effort_limits_agree_with_pinocchio(case: str) -> None:
    """velocity_limits and effort_limits are Pinocchio's reading of the URDF, joint by joint.

    Except where the URDF writes 0 (no limit): there Pinocchio keeps 0 and the arm +inf.
    """
    arm = load_arm(case)
    model = arm.pinocchio_model
    for limits, pinocchio_limits in (
        (arm.velocity_limits, model.velocityLimit),
        (arm.effort_limits, model.effortLimit),
    ):
        expected = np.where(np.asarray(pinocchio_limits) > 0, pinocchio_limits, np.inf)
        assert limits.shape == (arm.n,)
        np.testing.assert_array_equal(limits, expected)
        assert not limits.flags.writeable


def test_velocity_limits_follow_the_joint_vector(tmp_path: Path) -> None:
    """Velocity and effort limits come in joint-vector order, on a hand-written URDF.

    A locked joint's are left out, a continuous joint's kept, a joint without <limit> unlimited.
    """
    joint = (
        "<joint name='{name}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>"
        "<origin xyz='0 0 0.1'/><axis xyz='0 1 0'/>{limit}</joint>"
    )
    link = (
        "<link name='{}'><inertial><mass value='1'/>"
        "<inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01' iyz='0' izz='0.01'/></inertial></link>"
    )
    joints = (
        ("a", "revolute", "base", "l1", "<limit lower='-1' upper='1' effort='40' velocity='1.5'/>"),
        ("b", "revolute", "l1", "l2", "<limit lower='-1' upper='1' effort='30' velocity='2.5'/>"),
        ("c", "continuous", "l2", "l3", "<limit effort='20' velocity='3.5'/>"),
        ("d", "continuous", "l3", "l4", ""),
    )
    text = (
        "<robot name='r'>"
        + "".join(link.format(name) for name in ("base", "l1", "l2", "l3", "l4"))
        + "".join(
            joint.format(name=name, kind=kind, parent=parent, child=child, limit=limit)
            for name, kind, parent, child, limit in joints
        )
        + "</robot>"
    )
    path = tmp_path / "four.urdf"
    path.write_text(text)
    arm = ArmModel.from_urdf(path, tip="l4", locked_joints={"b": 0.3})
    assert arm.joint_names == ("a", "c", "d")
    np.testing.assert_array_equal(arm.velocity_limits, [1.5, 3.5, np.inf])
    np.testing.assert_array_equal(arm.effort_limits, [40.0, 20.0, np.inf])


def test_one_joint_arm_jacobian_is_a_column(tmp_path: Path) -> None:
    """A one-joint chain's J(q) is (1, 1) and equals the finite difference of h(q).

    (Pinocchio hands a 6 x 1 Jacobian back as a vector; the model must keep it a matrix.)
    """
    path = tmp_path / "one.urdf"
    path.write_text(
        "<robot name='one'><link name='base'/>"
        "<link name='arm'><inertial><mass value='1'/><inertia ixx='1' iyy='1' izz='1' "
        "ixy='0' ixz='0' iyz='0'/></inertial></link><link name='tip'/>"
        "<joint name='j' type='revolute'><parent link='base'/><child link='arm'/>"
        "<axis xyz='0 0 1'/><limit lower='-2' upper='2' effort='1' velocity='1'/></joint>"
        "<joint name='t' type='fixed'><parent link='arm'/><child link='tip'/>"
        "<origin xyz='0.5 0 0'/></joint></robot>"
    )
    arm = ArmModel.from_urdf(path, tip="tip", task_axes="y")
    step = 1e-6
    for q in (np.array([0.3]), np.array([-1.1])):
        numeric = (arm.position(q + step) - arm.position(q - step)) / (2 * step)
        assert arm.jacobian(q).shape == (1, 1)
        np.testing.assert_allclose(arm.jacobian(q)[:, 0], numeric, atol=1e-8)
