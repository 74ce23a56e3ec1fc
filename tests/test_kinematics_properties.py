"""Property tests: random serial chains, generated as URDF text, against Pinocchio.

Each chain has 1 to 8 moving joints (revolute about arbitrary or aligned unit axes,
continuous, prismatic), fixed joints in between, random origins (some components exactly
zero, some rotations multiples of π/2), a tip offset, and sometimes side branches off the
chain. Configurations include the singular-prone values 0 and ±π/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rled_control.kinematics import KinematicRegressor


@dataclass(frozen=True)
class JointSpec:
    """One generated joint: its type, origin and axis."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]

    def urdf(self) -> str:
        """The ``<joint>`` element."""
        xyz = " ".join(repr(v) for v in self.xyz)
        rpy = " ".join(repr(v) for v in self.rpy)
        axis = " ".join(repr(v) for v in self.axis)
        limit = (
            '<limit lower="-10" upper="10" effort="1" velocity="1"/>'
            if self.type in ("revolute", "prismatic")
            else ""
        )
        axis_element = f'<axis xyz="{axis}"/>' if self.type != "fixed" else ""
        return (
            f'<joint name="{self.name}" type="{self.type}"><parent link="{self.parent}"/>'
            f'<child link="{self.child}"/><origin xyz="{xyz}" rpy="{rpy}"/>{axis_element}'
            f"{limit}</joint>"
        )


@dataclass(frozen=True)
class ChainSpec:
    """A generated robot: chain joints, off-chain branch joints, tip link, task axes."""

    joints: tuple[JointSpec, ...]
    branches: tuple[JointSpec, ...]
    tip: str
    task_axes: str

    def urdf(self, origins: dict[str, float] | None = None) -> str:
        """The URDF text; ``origins`` overrides origin components ``<joint>.x|y|z`` [m]."""
        joints = list(self.joints)
        for name, value in (origins or {}).items():
            joint_name, _, axis = name.rpartition(".")
            k = next(i for i, j in enumerate(joints) if j.name == joint_name)
            xyz = list(joints[k].xyz)
            xyz["xyz".index(axis)] = float(value)
            joints[k] = replace(joints[k], xyz=(xyz[0], xyz[1], xyz[2]))
        links = {"base"} | {j.child for j in joints} | {j.child for j in self.branches}
        body = "".join(f'<link name="{link}"/>' for link in sorted(links))
        body += "".join(j.urdf() for j in [*joints, *self.branches])
        return f'<robot name="generated">{body}</robot>'


finite = st.floats(-0.6, 0.6, allow_nan=False, allow_infinity=False)
component = st.one_of(st.just(0.0), finite)
angle = st.one_of(
    st.just(0.0),
    st.sampled_from([math.pi / 2, -math.pi / 2, math.pi]),
    st.floats(-math.pi, math.pi, allow_nan=False),
)


@st.composite
def unit_axes(draw: st.DrawFn) -> tuple[float, float, float]:
    """An aligned (±e_i) or arbitrary unit axis."""
    if draw(st.booleans()):
        axis = [0.0, 0.0, 0.0]
        axis[draw(st.integers(0, 2))] = draw(st.sampled_from([1.0, -1.0]))
        return (axis[0], axis[1], axis[2])
    vector = np.array(draw(st.tuples(finite, finite, finite)))
    norm = float(np.linalg.norm(vector))
    if norm < 0.1:
        vector, norm = np.array([0.3, -0.5, 0.8]), float(np.linalg.norm([0.3, -0.5, 0.8]))
    unit = vector / norm
    return (float(unit[0]), float(unit[1]), float(unit[2]))


@st.composite
def chains(draw: st.DrawFn) -> ChainSpec:
    """A random serial chain with fixed joints, a tip offset and optional side branches."""
    moving = draw(st.integers(1, 8))
    types: list[str] = []
    for _ in range(moving):
        types.extend(["fixed"] * draw(st.integers(0, 1)))
        types.append(draw(st.sampled_from(["revolute", "revolute", "continuous", "prismatic"])))
    types.append("fixed")  # the tip offset
    joints = []
    parent = "base"
    for index, joint_type in enumerate(types):
        child = f"link{index}"
        joints.append(
            JointSpec(
                name=f"j{index}",
                type=joint_type,
                parent=parent,
                child=child,
                xyz=draw(st.tuples(component, component, component)),
                rpy=draw(st.tuples(angle, angle, angle)),
                axis=draw(unit_axes()),
            )
        )
        parent = child
    branches = []
    for index in range(draw(st.integers(0, 2))):
        attach = draw(st.sampled_from([j.parent for j in joints]))
        branches.append(
            JointSpec(
                name=f"side{index}",
                type="revolute",
                parent=attach,
                child=f"side_link{index}",
                xyz=(0.1, 0.0, 0.0),
                rpy=(0.0, 0.0, 0.0),
                axis=(0.0, 0.0, 1.0),
            )
        )
    task_axes = draw(st.sampled_from(["xyz", "xy", "yz", "xz", "x", "z"]))
    return ChainSpec(tuple(joints), tuple(branches), parent, task_axes)


class PinocchioChain:
    """Pinocchio FK and frame Jacobian of a URDF in the regressor's joint coordinates."""

    def __init__(self, urdf: str, tip: str, joint_names: tuple[str, ...], axes: str) -> None:
        self.model = pin.buildModelFromXML(urdf)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tip, pin.FrameType.BODY)
        self.joints = [self.model.joints[self.model.getJointId(n)] for n in joint_names]
        self.rows = ["xyz".index(a) for a in axes]

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (cos/sin for continuous joints, others at neutral)."""
        q_pin = pin.neutral(self.model)
        for joint, value in zip(self.joints, q, strict=True):
            if joint.nq == 2:
                q_pin[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
            else:
                q_pin[joint.idx_q] = value
        return q_pin

    def position(self, q: np.ndarray) -> np.ndarray:
        """Tip position on the task axes."""
        pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        return np.array(self.data.oMf[self.frame].translation)[self.rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational frame Jacobian (LOCAL_WORLD_ALIGNED), task rows, chain columns."""
        full = pin.computeFrameJacobian(
            self.model,
            self.data,
            self.configuration(q),
            self.frame,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        full = np.asarray(full).reshape(6, self.model.nv)  # a (6,) array when nv = 1
        columns = [joint.idx_v for joint in self.joints]
        return np.array(full[np.ix_(self.rows, columns)])


configurations = st.lists(
    st.one_of(st.sampled_from([0.0, math.pi / 2, -math.pi / 2]), st.floats(-math.pi, math.pi)),
    min_size=8,
    max_size=8,
)

PROPERTY_SETTINGS = settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@PROPERTY_SETTINGS
@given(spec=chains(), q_values=configurations, seed=st.integers(0, 2**16))
def test_random_chains_satisfy_the_regressor_identities(
    spec: ChainSpec, q_values: list[float], seed: int
) -> None:
    """Random chains satisfy every identity of the arm tests.

    Ĵ(θ_nom) and h(θ_nom) equal Pinocchio; Ĵq̇ = Yθ + Y0 (linearity in θ); dĴ/dt equals
    central differences; h(θ') and Ĵ(θ') equal Pinocchio of the URDF rewritten to θ';
    h = Y_h θ + h0 with Y_h θ_nom + h0 = Pinocchio; d/dt Y_h = Y_J and d/dt h0 = Y0 along q̇.
    """
    urdf = spec.urdf()
    reg = KinematicRegressor.from_urdf_text(
        urdf, spec.tip, spec.task_axes, cache_dir=False, backend="python"
    )
    truth = PinocchioChain(urdf, spec.tip, reg.joint_names, spec.task_axes)
    rng = np.random.default_rng(seed)
    q = np.array(q_values[: reg.n])
    qd = rng.normal(size=reg.n)

    np.testing.assert_allclose(reg.position(q, reg.theta_nominal), truth.position(q), atol=1e-10)
    np.testing.assert_allclose(reg.jacobian(q, reg.theta_nominal), truth.jacobian(q), atol=1e-10)

    theta_1 = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
    theta_2 = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
    Y = reg.Y(q, qd)
    np.testing.assert_allclose(
        (reg.jacobian(q, theta_1) - reg.jacobian(q, theta_2)) @ qd,
        Y @ (theta_1 - theta_2),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        reg.jacobian(q, theta_1) @ qd, Y @ theta_1 + reg.Y0(q, qd), atol=1e-12
    )

    theta_dot = rng.normal(size=reg.l)
    step = 1e-5
    central = (
        reg.jacobian(q + step * qd, theta_1 + step * theta_dot)
        - reg.jacobian(q - step * qd, theta_1 - step * theta_dot)
    ) / (2 * step)
    np.testing.assert_allclose(reg.jacobian_dot(q, qd, theta_1, theta_dot), central, atol=1e-7)

    Y_h = reg.Y_h(q)
    np.testing.assert_allclose(
        Y_h @ reg.theta_nominal + reg.h0(q), truth.position(q), rtol=0, atol=1e-10
    )
    np.testing.assert_allclose(Y_h @ theta_1 + reg.h0(q), reg.position(q, theta_1), atol=1e-12)
    np.testing.assert_allclose(
        (reg.Y_h(q + step * qd) - reg.Y_h(q - step * qd)) / (2 * step), Y, atol=1e-7
    )
    np.testing.assert_allclose(
        (reg.h0(q + step * qd) - reg.h0(q - step * qd)) / (2 * step), reg.Y0(q, qd), atol=1e-7
    )

    perturbed = PinocchioChain(
        spec.urdf(dict(zip(reg.names, theta_1, strict=True))),
        spec.tip,
        reg.joint_names,
        spec.task_axes,
    )
    np.testing.assert_allclose(reg.position(q, theta_1), perturbed.position(q), atol=1e-10)
    np.testing.assert_allclose(reg.jacobian(q, theta_1), perturbed.jacobian(q), atol=1e-10)


@PROPERTY_SETTINGS
@given(spec=chains())
def test_random_chains_report_every_offset_once(spec: ChainSpec) -> None:
    """Kept and dropped parameters partition the chain's nonzero offsets, correctly.

    Kept columns are nonzero and merged groups share one column on fresh samples; changing a
    dropped offset in the URDF shifts Pinocchio's tip by the same vector at every q (so it
    has no effect on Ẋ).
    """
    reg = KinematicRegressor.from_urdf_text(
        spec.urdf(), spec.tip, spec.task_axes, cache_dir=False, backend="python"
    )
    nonzero = reg.chain.nonzero_translation_names()
    assert set(reg.names) | set(reg.dropped) == set(nonzero)
    assert len(reg.names) + len(reg.dropped) == len(nonzero)
    rng = np.random.default_rng(0)
    stacked = np.vstack(
        [reg.Y(rng.uniform(-3, 3, reg.n), rng.normal(size=reg.n)) for _ in range(12)]
    )
    assert stacked.shape == (12 * reg.m, reg.l)
    assert np.all(np.max(np.abs(stacked), axis=0, initial=0.0) > 1e-10)
    assert reg.rank <= reg.l
    for group in reg.merged:
        columns = [reg.names.index(name) for name in group]
        for column in columns[1:]:
            np.testing.assert_allclose(stacked[:, column], stacked[:, columns[0]], atol=1e-9)
    if reg.dropped:
        nominal = PinocchioChain(spec.urdf(), spec.tip, reg.joint_names, spec.task_axes)
        values = {name: reg.chain.translation_value(name) + 0.1 for name in reg.dropped}
        shifted = PinocchioChain(spec.urdf(values), spec.tip, reg.joint_names, spec.task_axes)
        offsets = [
            shifted.position(q) - nominal.position(q)
            for q in (rng.uniform(-3, 3, reg.n) for _ in range(3))
        ]
        for offset in offsets[1:]:
            np.testing.assert_allclose(offset, offsets[0], atol=1e-9)
