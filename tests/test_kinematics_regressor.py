"""KinematicRegressor against Pinocchio (ArmModel), finite differences and its own cache."""

from __future__ import annotations

import gc
import hashlib
import json
import math
import os
import weakref
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.cli import main
from rled_control.errors import (
    InvalidParameterError,
    RLEDControlError,
    UnknownFrameError,
    UnsupportedChainError,
)
from rled_control.kinematics import (
    ClosedChainError,
    KinematicRegressor,
    MimicJointError,
    UnreachableTipError,
)

from .arms import ARM_CASES, PAPER_URDF, load_arm

ARMS = list(ARM_CASES)
SAMPLES = 6


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("regressor-cache")


@pytest.fixture(scope="module")
def regressors(cache_dir: Path) -> dict[str, KinematicRegressor]:
    return {case: KinematicRegressor(load_arm(case), cache_dir=cache_dir) for case in ARMS}


def random_states(
    n: int, seed: int, count: int = SAMPLES
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Seeded random (q, q̇), angles in [−π, π] (all arms' limits lie inside or near)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)


def rewrite_origins(urdf_text: str, values: dict[str, float]) -> str:
    """The URDF with the origin components ``<joint>.x|y|z`` set to ``values`` [m]."""
    root = ElementTree.fromstring(urdf_text)
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    for name, value in values.items():
        joint_name, _, axis = name.rpartition(".")
        joint = joints[joint_name]
        origin = joint.find("origin")
        if origin is None:
            origin = ElementTree.SubElement(joint, "origin")
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        xyz["xyz".index(axis)] = float(value)
        origin.set("xyz", " ".join(repr(v) for v in xyz))
    return ElementTree.tostring(root, encoding="unicode")


@pytest.mark.parametrize("case", ARMS)
def test_jacobian_and_position_equal_pinocchio_at_nominal(
    case: str, regressors: dict[str, KinematicRegressor]
) -> None:
    """At θ = θ_nominal the symbolic Ĵ and h equal Pinocchio's frame Jacobian and FK (1e-10)."""
    arm, reg = load_arm(case), regressors[case]
    assert reg.joint_names == arm.joint_names
    for q, _ in random_states(arm.n, seed=1):
        np.testing.assert_allclose(
            reg.jacobian(q, reg.theta_nominal), arm.jacobian(q), rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(
            reg.position(q, reg.theta_nominal), arm.position(q), rtol=0, atol=1e-10
        )


@pytest.mark.parametrize("case", ARMS)
def test_regressor_is_linear_in_theta(case: str, regressors: dict[str, KinematicRegressor]) -> None:
    """(Ĵ(q,θ1) − Ĵ(q,θ2)) q̇ = Y(q,q̇)(θ1 − θ2), and Ĵ(q,θ) q̇ = Y θ + Y0, for random θ."""
    reg = regressors[case]
    rng = np.random.default_rng(2)
    for q, qd in random_states(reg.n, seed=3):
        theta_1 = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        theta_2 = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        Y = reg.Y(q, qd)
        assert Y.shape == (reg.m, reg.l)
        difference = (reg.jacobian(q, theta_1) - reg.jacobian(q, theta_2)) @ qd
        np.testing.assert_allclose(difference, Y @ (theta_1 - theta_2), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            reg.jacobian(q, theta_1) @ qd, Y @ theta_1 + reg.Y0(q, qd), rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("case", ARMS)
def test_jacobian_dot_matches_central_differences(
    case: str, regressors: dict[str, KinematicRegressor]
) -> None:
    """dĴ/dt along (q̇, θ̇) equals the central difference of Ĵ along (q̇, θ̇)."""
    reg = regressors[case]
    rng = np.random.default_rng(4)
    step = 1e-5
    for q, qd in random_states(reg.n, seed=5, count=3):
        theta = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        theta_dot = rng.normal(size=reg.l)
        forward = reg.jacobian(q + step * qd, theta + step * theta_dot)
        backward = reg.jacobian(q - step * qd, theta - step * theta_dot)
        np.testing.assert_allclose(
            reg.jacobian_dot(q, qd, theta, theta_dot),
            (forward - backward) / (2 * step),
            rtol=0,
            atol=1e-7,
        )


@pytest.mark.parametrize("case", ARMS)
@pytest.mark.filterwarnings("ignore::rled_control.errors.InertiaWarning")  # tests/test_inertia.py
def test_perturbed_kinematics_equal_pinocchio_of_rewritten_urdf(
    case: str, regressors: dict[str, KinematicRegressor], tmp_path: Path
) -> None:
    """h(q, θ') and Ĵ(q, θ') equal Pinocchio on a URDF whose joint origins were set to θ'."""
    arm, reg = load_arm(case), regressors[case]
    rng = np.random.default_rng(6)
    theta = reg.theta_nominal + rng.uniform(-0.05, 0.05, reg.l)
    path = tmp_path / "perturbed.urdf"
    path.write_text(rewrite_origins(arm.urdf_text, dict(zip(reg.names, theta, strict=True))))
    perturbed = ArmModel.from_urdf(
        path, arm.tip, arm.task_axes, locked_joints=dict(arm.locked_joints)
    )
    assert perturbed.joint_names == reg.joint_names
    for q, _ in random_states(reg.n, seed=7, count=4):
        np.testing.assert_allclose(reg.position(q, theta), perturbed.position(q), atol=1e-10)
        np.testing.assert_allclose(reg.jacobian(q, theta), perturbed.jacobian(q), atol=1e-10)


@pytest.mark.parametrize("case", ARMS)
def test_position_is_affine_in_theta(case: str, regressors: dict[str, KinematicRegressor]) -> None:
    """h(q, θ) = Y_h(q) θ + h0(q) for random θ; at θ_nominal it is Pinocchio's tip position."""
    arm, reg = load_arm(case), regressors[case]
    rng = np.random.default_rng(20)
    for q, _ in random_states(reg.n, seed=21):
        Y_h = reg.Y_h(q)
        assert Y_h.shape == (reg.m, reg.l) and reg.h0(q).shape == (reg.m,)
        theta = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        np.testing.assert_allclose(
            Y_h @ theta + reg.h0(q), reg.position(q, theta), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            Y_h @ reg.theta_nominal + reg.h0(q), arm.position(q), rtol=0, atol=1e-10
        )


@pytest.mark.parametrize("case", ARMS)
def test_position_regressor_equals_finite_differences_in_theta(
    case: str, regressors: dict[str, KinematicRegressor]
) -> None:
    """Each column of Y_h(q) is the central difference of h(q, θ) along that parameter."""
    reg = regressors[case]
    rng = np.random.default_rng(22)
    step = 1e-4
    for q, _ in random_states(reg.n, seed=23, count=3):
        theta = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        columns = [
            (reg.position(q, theta + step * unit) - reg.position(q, theta - step * unit))
            / (2 * step)
            for unit in np.eye(reg.l)
        ]
        np.testing.assert_allclose(
            reg.Y_h(q), np.array(columns).T.reshape(reg.m, reg.l), rtol=0, atol=1e-9
        )


@pytest.mark.parametrize("case", ARMS)
def test_position_regressor_differentiates_to_the_velocity_regressor(
    case: str, regressors: dict[str, KinematicRegressor]
) -> None:
    """d/dt Y_h(q) along q̇ equals Y_J(q, q̇), and d/dt h0(q) equals Y0(q, q̇).

    So d/dt (Y_h θ + h0) = Y_J θ + Y0 = Ĵ q̇ (central differences along q̇, 1e-7).
    """
    reg = regressors[case]
    step = 1e-5
    for q, qd in random_states(reg.n, seed=24, count=3):
        forward, backward = q + step * qd, q - step * qd
        np.testing.assert_allclose(
            (reg.Y_h(forward) - reg.Y_h(backward)) / (2 * step), reg.Y(q, qd), rtol=0, atol=1e-7
        )
        np.testing.assert_allclose(
            (reg.h0(forward) - reg.h0(backward)) / (2 * step), reg.Y0(q, qd), rtol=0, atol=1e-7
        )


@pytest.mark.parametrize("case", ARMS)
def test_c_and_python_backends_agree(
    case: str, regressors: dict[str, KinematicRegressor], cache_dir: Path
) -> None:
    """The compiled C kernels and the generated Python give the same numbers (1e-12)."""
    compiled = regressors[case]
    python = KinematicRegressor(load_arm(case), cache_dir=cache_dir, backend="python")
    assert python.backend == "python" and python.build_info.from_cache
    if compiled.backend != "c":
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(8)
    for q, qd in random_states(compiled.n, seed=9, count=3):
        theta = compiled.theta_nominal + 0.1 * rng.normal(size=compiled.l)
        theta_dot = rng.normal(size=compiled.l)
        for name, args in (
            ("position", (q, theta)),
            ("jacobian", (q, theta)),
            ("Y", (q, qd)),
            ("Y0", (q, qd)),
            ("jacobian_dot", (q, qd, theta, theta_dot)),
            ("Y_h", (q,)),
            ("h0", (q,)),
        ):
            np.testing.assert_allclose(
                getattr(compiled, name)(*args), getattr(python, name)(*args), atol=1e-12
            )


@pytest.mark.parametrize("case", ARMS)
def test_dropped_and_merged_columns(case: str, regressors: dict[str, KinematicRegressor]) -> None:
    """Dropped = nonzero offsets missing from θ; merged groups have coinciding Y columns.

    Checked on fresh random samples; every kept column is nonzero there.
    """
    reg = regressors[case]
    nonzero = set(reg.chain.nonzero_translation_names())
    assert set(reg.names) | set(reg.dropped) == nonzero
    assert not set(reg.names) & set(reg.dropped)
    blocks = [reg.Y(q, qd) for q, qd in random_states(reg.n, seed=10)]
    stacked = np.vstack(blocks)
    assert np.all(np.max(np.abs(stacked), axis=0) > 1e-6)
    for group in reg.merged:
        columns = [reg.names.index(name) for name in group]
        for column in columns[1:]:
            np.testing.assert_allclose(stacked[:, column], stacked[:, columns[0]], atol=1e-12)


def test_paper_robot_has_the_three_parameters_of_a4(
    regressors: dict[str, KinematicRegressor],
) -> None:
    """DESIGN A4: θ_J = (joint-2 origin x, tip x, tip y) = (l1, l2 + l_o cos q0, l_o sin q0)."""
    reg = regressors["paper"]
    l1 = l2 = 0.4318
    l_o, q0 = 0.2, math.radians(30.0)
    assert reg.names == ("joint2.x", "tip_joint.x", "tip_joint.y")
    np.testing.assert_allclose(
        reg.theta_nominal, [l1, l2 + l_o * math.cos(q0), l_o * math.sin(q0)], atol=1e-12
    )
    assert reg.dropped == () and reg.merged == () and reg.rank == 3


def test_paper_four_parameter_form_merges_two_columns(tmp_path: Path) -> None:
    """The paper's four-parameter form has two identical columns, reported as merged.

    With (l1, l2, l_o cos q0, l_o sin q0) as separate origins, the l2 and l_o cos q0 columns
    coincide (DESIGN A4).
    """
    root = ElementTree.fromstring(PAPER_URDF.read_text())
    tip_joint = next(j for j in root.findall("joint") if j.get("name") == "tip_joint")
    tip_joint.find("parent").set("link", "end2")  # type: ignore[union-attr]
    tip_joint.find("origin").set("xyz", f"{0.2 * math.cos(math.pi / 6)!r} 0.1 0")  # type: ignore[union-attr]
    ElementTree.SubElement(root, "link", name="end2")
    end = ElementTree.SubElement(root, "joint", name="end2_joint", type="fixed")
    ElementTree.SubElement(end, "parent", link="link2")
    ElementTree.SubElement(end, "child", link="end2")
    ElementTree.SubElement(end, "origin", xyz="0.4318 0 0", rpy="0 0 0")
    reg = KinematicRegressor.from_urdf_text(
        ElementTree.tostring(root, encoding="unicode"), "tip", "xy", cache_dir=tmp_path
    )
    assert reg.names == ("joint2.x", "end2_joint.x", "tip_joint.x", "tip_joint.y")
    assert reg.merged == (("end2_joint.x", "tip_joint.x"),)
    assert reg.rank == 3
    # both members keep their own Y_h column; here the columns coincide too (same link axis)
    rng = np.random.default_rng(25)
    for q, _ in random_states(reg.n, seed=26, count=3):
        Y_h = reg.Y_h(q)
        np.testing.assert_allclose(Y_h[:, 1], Y_h[:, 2], atol=1e-12)
        theta = reg.theta_nominal + 0.1 * rng.normal(size=reg.l)
        np.testing.assert_allclose(Y_h @ theta + reg.h0(q), reg.position(q, theta), atol=1e-12)


def test_parameter_subset_keeps_the_others_known(
    regressors: dict[str, KinematicRegressor], cache_dir: Path
) -> None:
    """A parameter subset keeps the other offsets known: Ĵ(θ_nom) = Pinocchio, Ĵq̇ = Yθ + Y0.

    Y0 then carries the known offsets' share, and Y is the full regressor's column subset.
    """
    arm, full = load_arm("panda"), regressors["panda"]
    subset = ["panda_joint5.y", "panda_joint3.y", "panda_hand_tcp_joint.z"]
    reg = KinematicRegressor(arm, parameters=subset, cache_dir=cache_dir)
    assert reg.names == ("panda_joint3.y", "panda_joint5.y", "panda_hand_tcp_joint.z")
    columns = [full.names.index(name) for name in reg.names]
    for q, qd in random_states(reg.n, seed=11, count=3):
        np.testing.assert_allclose(reg.jacobian(q, reg.theta_nominal), arm.jacobian(q), atol=1e-10)
        np.testing.assert_allclose(reg.Y(q, qd), full.Y(q, qd)[:, columns], atol=1e-12)
        np.testing.assert_allclose(
            reg.jacobian(q, reg.theta_nominal) @ qd,
            reg.Y(q, qd) @ reg.theta_nominal + reg.Y0(q, qd),
            atol=1e-12,
        )
    with pytest.raises(InvalidParameterError, match="panda_joint1.x"):
        KinematicRegressor(arm, parameters=["panda_joint9.q"], cache_dir=cache_dir)


def test_locked_joint_on_the_chain_keeps_its_value(cache_dir: Path) -> None:
    """A joint locked on the chain acts as fixed at its value: Ĵ and h equal Pinocchio's.

    The offsets of the locked joint and of later joints stay parameters.
    """
    arm = ArmModel.from_example_robot_data(
        "panda", "panda_hand_tcp", locked_joints={"panda_joint4": -1.3}
    )
    reg = KinematicRegressor(arm, cache_dir=cache_dir)
    assert "panda_joint4" not in reg.joint_names and "panda_joint5.y" in reg.names
    for q, _ in random_states(reg.n, seed=12, count=4):
        np.testing.assert_allclose(reg.jacobian(q, reg.theta_nominal), arm.jacobian(q), atol=1e-10)
        np.testing.assert_allclose(reg.position(q, reg.theta_nominal), arm.position(q), atol=1e-10)


def test_regressor_keeps_no_reference_to_the_arm(cache_dir: Path) -> None:
    """The regressor holds neither the ArmModel nor any Pinocchio object.

    So it cannot read the true model: the arm is garbage-collected while the regressor lives.
    """
    arm = ArmModel.from_urdf(PAPER_URDF, "tip", "xy", gravity=(0.0, -9.81, 0.0))
    reg = KinematicRegressor(arm, cache_dir=cache_dir)
    alive = weakref.ref(arm)
    del arm
    gc.collect()
    assert alive() is None

    seen: set[int] = set()
    stack: list[object] = [reg]
    while stack:
        item = stack.pop()
        if id(item) in seen:
            continue
        seen.add(id(item))
        module = type(item).__module__
        assert not module.startswith("pinocchio"), f"regressor holds a {type(item)}"
        assert not isinstance(item, ArmModel)
        if isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, (list, tuple, set, frozenset)):
            stack.extend(item)
        elif hasattr(item, "__dict__") and not isinstance(item, type):
            stack.extend(vars(item).values())
    assert reg.position(np.zeros(2), reg.theta_nominal).shape == (2,)


# ---------------------------------------------------------------------------- symbolic
def test_symbolic_regressor_is_free_of_theta_and_jacobian_is_not() -> None:
    """Symbolically, Y_J's and Y_h's expressions reach no θ symbol while Ĵ's and h's do."""
    from rled_control.kinematics.chain import parse_chain
    from rled_control.kinematics.symbolic import derive

    chain = parse_chain(PAPER_URDF.read_text(), "tip", "xy")
    derivation = derive(chain, chain.nonzero_translation_names())
    theta = set(derivation.symbols.theta)
    assert not derivation.program.leaves(derivation.regressor) & theta
    assert not derivation.program.leaves(derivation.position_regressor) & theta
    assert derivation.program.leaves(derivation.jacobian) & theta == theta
    assert derivation.program.leaves(derivation.position) & theta == theta


def test_symbolic_position_of_paper_robot_is_the_two_link_formula() -> None:
    """Inlined h(q, θ) of the paper robot equals the textbook planar two-link formula.

    h = θ1 (c1, s1) + θ2 (c12, s12) + θ3 (−s12, c12), c12 = cos(q1 + q2), in c/s symbols.
    """
    import sympy as sp

    from rled_control.kinematics.chain import parse_chain
    from rled_control.kinematics.symbolic import derive

    chain = parse_chain(PAPER_URDF.read_text(), "tip", "xy")
    derivation = derive(chain, chain.nonzero_translation_names())
    symbols = derivation.symbols
    c1, c2 = (sp.Symbol("c0"), sp.Symbol("c1"))
    s1, s2 = (sp.Symbol("s0"), sp.Symbol("s1"))
    assert symbols.cos == (c1, c2) and symbols.sin == (s1, s2)
    t1, t2, t3 = symbols.theta
    c12, s12 = c1 * c2 - s1 * s2, s1 * c2 + c1 * s2
    expected = (t1 * c1 + t2 * c12 - t3 * s12, t1 * s1 + t2 * s12 + t3 * c12)
    for h, formula in zip(derivation.position, expected, strict=True):
        assert sp.expand(derivation.program.inline(h) - formula) == 0
    # Y_h = ∂h/∂θ row by row: [c1, c12, −s12; s1, s12, c12]
    for row, formula in enumerate(expected):
        for column, t in enumerate((t1, t2, t3)):
            entry = derivation.position_regressor[3 * row + column]
            assert sp.expand(derivation.program.inline(entry) - formula.diff(t)) == 0


# ---------------------------------------------------------------------------- errors
def _two_link(extra: str = "", joint2: str = "") -> str:
    return f"""<robot name="t">
  <link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>{joint2}</joint>
  <joint name="tj" type="fixed"><parent link="b"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
  {extra}
</robot>"""


def test_mimic_joint_on_the_chain_is_an_error() -> None:
    """A mimic joint on the chain raises MimicJointError (an UnsupportedChainError) naming it."""
    with pytest.raises(MimicJointError, match="'j2' on the chain mimics joint 'j1'") as info:
        KinematicRegressor.from_urdf_text(
            _two_link(joint2='<mimic joint="j1"/>'), "tip", cache_dir=False
        )
    assert isinstance(info.value, UnsupportedChainError) and info.value.mimicked == "j1"


def test_closed_chain_is_an_error() -> None:
    """A link that is the child of two joints (a closed loop) raises ClosedChainError."""
    loop = """<joint name="loop" type="revolute"><parent link="base"/><child link="b"/>
      <axis xyz="0 0 1"/></joint>"""
    with pytest.raises(ClosedChainError, match="link 'b' is the child of several") as info:
        KinematicRegressor.from_urdf_text(_two_link(extra=loop), "tip", cache_dir=False)
    assert set(info.value.joints) == {"j2", "loop"}
    assert isinstance(info.value, ValueError)


def test_tip_not_reachable_from_the_base_is_an_error() -> None:
    """A tip in a separate tree (no joint path from the base) raises UnreachableTipError."""
    island = """<link name="island"/><link name="far"/>
      <joint name="floating_bit" type="fixed"><parent link="island"/><child link="far"/></joint>"""
    with pytest.raises(UnreachableTipError, match="not reachable from the base link 'base'"):
        KinematicRegressor.from_urdf_text(_two_link(extra=island), "far", cache_dir=False)


def test_unknown_tip_lists_the_frames() -> None:
    """An unknown tip raises UnknownFrameError (a KeyError) listing links and joints."""
    with pytest.raises(UnknownFrameError, match="'j2'") as info:
        KinematicRegressor.from_urdf_text(_two_link(), "nowhere", cache_dir=False)
    assert isinstance(info.value, KeyError) and "tip" in info.value.available


def test_joint_name_as_tip_means_its_child_link(tmp_path: Path) -> None:
    """Tip = a joint name gives the same map as its child link (Pinocchio's joint frame)."""
    by_joint = KinematicRegressor.from_urdf_text(_two_link(), "tj", cache_dir=tmp_path)
    by_link = KinematicRegressor.from_urdf_text(_two_link(), "tip", cache_dir=tmp_path)
    q = np.array([0.4, -1.1])
    np.testing.assert_array_equal(
        by_joint.jacobian(q, by_joint.theta_nominal), by_link.jacobian(q, by_link.theta_nominal)
    )
    assert by_joint.names == by_link.names == ("j2.x", "tj.x")
    assert by_joint.dropped == ("j1.z",)


# ---------------------------------------------------------------------------- cache
def _entry(reg: KinematicRegressor) -> Path:
    path = reg.build_info.cache_file
    assert path is not None and path.is_file()
    return path


def _check(reg: KinematicRegressor) -> None:
    arm = load_arm("paper")
    for q, _ in random_states(2, seed=13, count=2):
        np.testing.assert_allclose(reg.jacobian(q, reg.theta_nominal), arm.jacobian(q), atol=1e-10)


@pytest.mark.parametrize(
    "damage",
    ["truncate", "garbage", "edit_without_checksum", "edit_with_checksum", "old_format"],
)
def test_corrupt_cache_entry_is_rebuilt(tmp_path: Path, damage: str) -> None:
    """A truncated, garbage, tampered or outdated cache entry is rebuilt, never trusted.

    An intact entry is loaded, before the damage and again after the rebuild.
    """
    arm = load_arm("paper")
    first = KinematicRegressor(arm, cache_dir=tmp_path, backend="python")
    assert not first.build_info.from_cache
    assert KinematicRegressor(arm, cache_dir=tmp_path, backend="python").build_info.from_cache
    path = _entry(first)
    text = path.read_text()
    record = json.loads(text)
    if damage == "truncate":
        path.write_text(text[: len(text) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00\xff not json")
    elif damage in ("edit_without_checksum", "edit_with_checksum"):
        source = record["payload"]["python_source"]
        record["payload"]["python_source"] = source.replace(" + ", " - ", 1)
        if damage == "edit_with_checksum":
            from rled_control.kinematics import codegen

            record["checksum"] = codegen._payload_checksum(record["payload"])
        path.write_text(json.dumps(record))
    else:
        record["format"] = record["format"] - 1
        path.write_text(json.dumps(record))
    rebuilt = KinematicRegressor(arm, cache_dir=tmp_path, backend="python")
    assert not rebuilt.build_info.from_cache
    _check(rebuilt)
    assert KinematicRegressor(arm, cache_dir=tmp_path, backend="python").build_info.from_cache


def test_corrupt_compiled_library_is_recompiled(tmp_path: Path) -> None:
    """A damaged compiled library fails its checksum and is recompiled before any use.

    The damaged file replaces the library (as a crash mid-write would leave it for the next
    process); the loaded copy of this process is not touched.
    """
    arm = load_arm("paper")
    first = KinematicRegressor(arm, cache_dir=tmp_path)
    if first.backend != "c":
        pytest.skip("no C compiler on this machine")
    (library,) = tmp_path.glob("*.so")
    good = library.read_bytes()
    damaged = tmp_path / "damaged.tmp"
    damaged.write_bytes(good[:100])
    os.replace(damaged, library)
    again = KinematicRegressor(arm, cache_dir=tmp_path)
    assert again.backend == "c" and again.build_info.from_cache
    assert hashlib.sha256(library.read_bytes()).hexdigest() == hashlib.sha256(good).hexdigest()
    _check(again)


def test_cache_key_separates_inputs(tmp_path: Path) -> None:
    """Different URDF text, task axes or parameter sets get different cache entries."""
    arm = load_arm("paper")
    keys = {
        KinematicRegressor(arm, cache_dir=tmp_path, backend="python").build_info.key,
        KinematicRegressor(
            arm, parameters=["joint2.x"], cache_dir=tmp_path, backend="python"
        ).build_info.key,
        KinematicRegressor.from_urdf_text(
            arm.urdf_text, "tip", "xyz", cache_dir=tmp_path, backend="python"
        ).build_info.key,
        KinematicRegressor.from_urdf_text(
            arm.urdf_text.replace("0.4318 0 0", "0.5 0 0", 1),
            "tip",
            "xy",
            cache_dir=tmp_path,
            backend="python",
        ).build_info.key,
    }
    assert len(keys) == 4
    assert len(list(tmp_path.glob("*.json"))) == 4


# ---------------------------------------------------------------------------- CLI
def test_cli_prints_parameter_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``rled-control regressor`` prints names, nominal values, dropped/merged and timings."""
    code = main(
        [
            "regressor",
            str(PAPER_URDF),
            "--tip",
            "tip",
            "--task-axes",
            "xy",
            "--param",
            "joint1.z",
            "--param",
            "joint2.x",
            "--cache-dir",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "joint2.x" in out and "0.4318" in out and " m" in out
    assert "joint1.z = 0 m" in out  # requested but unidentifiable: dropped
    assert "jacobian" in out and "us" in out and "build:" in out


def test_cli_reports_errors(capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown tip is reported as an error with exit code 2, listing the frames."""
    assert main(["regressor", str(PAPER_URDF), "--tip", "nowhere", "--no-cache"]) == 2
    assert "tip_joint" in capsys.readouterr().err
    assert issubclass(UnknownFrameError, RLEDControlError)
