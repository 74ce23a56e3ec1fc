"""The URDF structure reader shared by the arm model and the kinematic regressor."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pytest

from rled_control.arm.model import ArmModel, describe_frames
from rled_control.arm.urdf import parse_urdf, read_urdf_file
from rled_control.errors import UrdfNotFoundError, UrdfParseError
from rled_control.kinematics import KinematicRegressor

from .arms import PAPER_URDF, load_arm

JOINT = (
    "<joint name='{name}' type='{type}'><parent link='a'/><child link='{child}'/>"
    "<origin xyz='{xyz}' rpy='0 0 0.5'/><axis xyz='0 0 1'/>{limit}</joint>"
)


def robot(*joints: str) -> str:
    """URDF text with links a, b, c and the given joint elements."""
    return (
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        + "".join(joints)
        + "</robot>"
    )


def test_origins_axes_and_limits_are_read_as_written() -> None:
    """xyz, rpy, axis and limits come back as written; absent or 0/0 limits are infinite."""
    text = robot(
        JOINT.format(
            name="j1",
            type="revolute",
            child="b",
            xyz="0.1 0.2 0.3",
            limit="<limit lower='-1' upper='2' effort='1' velocity='1'/>",
        ),
        JOINT.format(
            name="j2",
            type="prismatic",
            child="c",
            xyz="0 0 0",
            limit="<limit lower='0' upper='0' effort='1' velocity='1'/>",
        ),
    )
    description = parse_urdf(text)
    j1, j2 = description.joints["j1"], description.joints["j2"]
    assert (j1.xyz, j1.rpy, j1.axis, j1.lower, j1.upper) == (
        (0.1, 0.2, 0.3),
        (0.0, 0.0, 0.5),
        (0.0, 0.0, 1.0),
        -1.0,
        2.0,
    )
    assert j2.lower == -math.inf and j2.upper == math.inf
    assert description.links == ("a", "b", "c")


def test_paper_robot_joints_match_the_arm_model() -> None:
    """The reader's moving joints of the paper's URDF are the ArmModel's joints, in order."""
    description = parse_urdf(PAPER_URDF.read_text())
    moving = [j.name for j in description.joints.values() if j.type != "fixed"]
    assert tuple(moving) == load_arm("paper").joint_names


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            robot(JOINT.format(name="j", type="fixed", child="b", xyz="0 0", limit="")),
            "expected 3 finite numbers, got '0 0'",
        ),
        (
            robot(JOINT.format(name="j", type="fixed", child="b", xyz="0 x 0", limit="")),
            "cannot read numbers from '0 x 0'",
        ),
        (
            robot(
                JOINT.format(name="j", type="fixed", child="b", xyz="0 0 0", limit=""),
                JOINT.format(name="j", type="fixed", child="c", xyz="0 0 0", limit=""),
            ),
            "joint 'j' is defined twice",
        ),
        (
            "<robot name='r'><joint name='j' type='fixed'><parent link='a'/></joint></robot>",
            "lacks a name, a type, a <parent> or a <child>",
        ),
        ("<model/>", "root element is <model>, expected <robot>"),
        (
            robot(
                JOINT.format(
                    name="j",
                    type="revolute",
                    child="b",
                    xyz="0 0 0",
                    limit="<limit lower='abc' upper='1' effort='1' velocity='1'/>",
                )
            ),
            "joint 'j' lower limit: cannot read a number from 'abc'",
        ),
        (
            robot(
                JOINT.format(
                    name="j",
                    type="prismatic",
                    child="b",
                    xyz="0 0 0",
                    limit="<limit lower='1' upper='-1' effort='1' velocity='1'/>",
                )
            ),
            "joint 'j' <limit>: lower = 1 must not exceed upper = -1",
        ),
    ],
)
def test_malformed_joints_are_reported(text: str, message: str) -> None:
    """Each malformed element raises UrdfParseError naming the joint and what is wrong."""
    with pytest.raises(UrdfParseError, match=message):
        parse_urdf(text, "bad.urdf")


def test_velocity_and_effort_limits_are_read_as_written() -> None:
    """<limit velocity effort> come back as written, continuous joints included.

    0 or absent is +inf (the URDF convention of "no limit" that the position limits follow).
    """
    text = robot(
        JOINT.format(
            name="j1",
            type="revolute",
            child="b",
            xyz="0 0 0",
            limit="<limit lower='-1' upper='1' effort='12.5' velocity='2.5'/>",
        ),
        JOINT.format(
            name="j2",
            type="continuous",
            child="c",
            xyz="0 0 0",
            limit="<limit effort='0' velocity='7'/>",
        ),
    )
    j1, j2 = parse_urdf(text).joints.values()
    assert (j1.velocity, j1.effort) == (2.5, 12.5)
    assert (j2.velocity, j2.effort) == (7.0, math.inf)
    unlimited = parse_urdf(
        robot(JOINT.format(name="j", type="continuous", child="b", xyz="0 0 0", limit=""))
    )
    assert (unlimited.joints["j"].velocity, unlimited.joints["j"].effort) == (math.inf, math.inf)


@pytest.mark.parametrize(
    ("limit", "message"),
    [
        ("<limit lower='-1' upper='1' effort='1' velocity='-2'/>", "velocity limit is -2"),
        ("<limit lower='-1' upper='1' effort='fast' velocity='1'/>", "effort limit: cannot read"),
        ("<limit lower='low' upper='1' effort='1' velocity='1'/>", "lower limit: cannot read"),
        (
            "<limit lower='-1' upper='nan' effort='1' velocity='1'/>",
            "upper limit: expected a finite number",
        ),
    ],
)
def test_malformed_limits_are_reported(limit: str, message: str) -> None:
    """A negative rate limit or a limit that is not a number raises UrdfParseError naming it."""
    text = robot(JOINT.format(name="j", type="revolute", child="b", xyz="0 0 0", limit=limit))
    with pytest.raises(UrdfParseError, match=f"joint 'j' {message}"):
        parse_urdf(text, "bad.urdf")


def test_inertials_are_read_as_written() -> None:
    """<inertial> mass, origin and the six inertia entries come back as written."""
    text = (
        "<robot name='r'><link name='a'><inertial><origin xyz='0.1 0 0.2' rpy='0 0.5 0'/>"
        "<mass value='2.5'/><inertia ixx='1' ixy='0.1' ixz='0.2' iyy='2' iyz='0.3' izz='3'/>"
        "</inertial></link><link name='b'/></robot>"
    )
    description = parse_urdf(text)
    inertial = description.inertials["a"]
    assert (inertial.mass, inertial.xyz, inertial.rpy) == (2.5, (0.1, 0.0, 0.2), (0.0, 0.5, 0.0))
    assert inertial.inertia_matrix() == ((1.0, 0.1, 0.2), (0.1, 2.0, 0.3), (0.2, 0.3, 3.0))
    assert description.links_with_inertia == {"a"}


#: the three readers of a URDF file: the arm model, the frame listing, the regressor
READERS: dict[str, Callable[[Path], object]] = {
    "ArmModel.from_urdf": lambda path: ArmModel.from_urdf(path, tip="tip"),
    "describe_frames": describe_frames,
    "KinematicRegressor.from_urdf": lambda path: KinematicRegressor.from_urdf(
        path, "tip", cache_dir=False
    ),
}


@pytest.mark.parametrize("reader", READERS)
def test_a_folder_or_a_binary_file_is_refused_by_every_reader(reader: str, tmp_path: Path) -> None:
    """A folder is UrdfNotFoundError and a non-UTF-8 file UrdfParseError, for every reader."""
    with pytest.raises(UrdfNotFoundError, match="is a folder, not a URDF file"):
        READERS[reader](tmp_path)
    binary = tmp_path / "arm.urdf"
    binary.write_bytes(b"\xff\xfe\x00<robot/>")
    with pytest.raises(UrdfParseError, match=r"not UTF-8 text \(byte 0xff at offset 0\)"):
        READERS[reader](binary)
    with pytest.raises(UrdfNotFoundError, match="URDF file not found"):
        READERS[reader](tmp_path / "missing.urdf")


def test_read_urdf_file_returns_the_absolute_path_and_the_text() -> None:
    """read_urdf_file gives the resolved path and the file's text, which parses as written."""
    path, text = read_urdf_file(PAPER_URDF)
    assert path == PAPER_URDF.resolve() and path.is_absolute()
    assert text == PAPER_URDF.read_text(encoding="utf-8")
    assert parse_urdf(text).robot_name
