"""Pinocchio's URDF reader and the structure reader read a file alike, and a load reads it once.

Pinocchio (urdfdom on TinyXML2) reads no DTD: ``name="&jn;"`` stays the literal joint
``&jn;`` to the dynamics, while an XML reader expands it. Before the DOCTYPE gate the same file
was the joint ``joint_one`` to ``rled-control frames`` and ``&jn;`` to ``ArmModel``, and
``rled-control info --tip b`` failed with "joint vector entry '&jn;' does not exist ...
Available joint names: ['joint_one']". Now every reader refuses such a file with one error.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import quoteattr

import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rled_control.arm.model import ArmModel, describe_frames
from rled_control.arm.urdf import parse_urdf
from rled_control.errors import UrdfDoctypeError, UrdfParseError
from rled_control.kinematics import KinematicRegressor
from tests.test_cli_run import run_cli as run_cli_text

from .arms import PAPER_URDF

INERTIAL = (
    "<inertial><mass value='1'/>"
    "<inertia ixx='0.1' iyy='0.1' izz='0.1' ixy='0' ixz='0' iyz='0'/></inertial>"
)


def two_links(joint_name: str, doctype: str = "", joint_type: str = "type='revolute'") -> str:
    """URDF text: links a and b, one joint named ``joint_name`` (as written), a DOCTYPE first."""
    return (
        f"<?xml version='1.0'?>\n{doctype}\n<robot name='r'>"
        f"<link name='a'>{INERTIAL}</link><link name='b'>{INERTIAL}</link>"
        f"<joint name={joint_name} {joint_type}><parent link='a'/><child link='b'/>"
        "<origin xyz='0 0 0.1'/><axis xyz='0 0 1'/>"
        "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
    )


ENTITY_URDF = two_links("'&jn;'", "<!DOCTYPE robot [<!ENTITY jn 'joint_one'>]>")

#: every reader of a URDF file: the arm model (Pinocchio after the structure), the frame
#: listing and the regressor (the structure alone)
READERS: dict[str, Callable[[Path], object]] = {
    "ArmModel.from_urdf": lambda path: ArmModel.from_urdf(path, tip="b", task_axes="x"),
    "describe_frames": describe_frames,
    "KinematicRegressor.from_urdf": lambda path: KinematicRegressor.from_urdf(
        path, "b", "x", cache_dir=False, backend="python"
    ),
}


@pytest.mark.parametrize("reader", READERS)
def test_a_declared_entity_is_the_same_error_for_every_reader(reader: str, tmp_path: Path) -> None:
    """An entity declared in the DOCTYPE and used in a name: one error naming file and entity.

    Before the gate, ArmModel loaded the joint '&jn;' and the two structure readers the joint
    'joint_one' from this file.
    """
    urdf = tmp_path / "entity.urdf"
    urdf.write_text(ENTITY_URDF)
    with pytest.raises(UrdfDoctypeError) as caught:
        READERS[reader](urdf)
    error = caught.value
    assert isinstance(error, UrdfParseError) and isinstance(error, ValueError)
    assert (error.path, error.line, error.declaration, error.name) == (
        str(urdf),
        2,
        "entity",
        "jn",
    )
    assert str(error).startswith(f"malformed URDF '{urdf}': line 2: its <!DOCTYPE> declares")
    assert "the XML entity 'jn'" in str(error) and "'&jn;'" in str(error)


@pytest.mark.parametrize("command", ["frames", "info", "regressor", "run"])
def test_a_declared_entity_is_one_line_on_every_command(command: str, tmp_path: Path) -> None:
    """Every command that reads a URDF stops at the DOCTYPE with the same one-line error.

    (``frames`` listed the joint 'joint_one' and ``info`` failed on '&jn;' before.)
    """
    urdf = tmp_path / "entity.urdf"
    urdf.write_text(ENTITY_URDF)
    argv: list[object] = {
        "frames": ["frames", urdf],
        "info": ["info", urdf, "--tip", "b", "--task-axes", "x"],
        "regressor": ["regressor", urdf, "--tip", "b", "--task-axes", "x", "--no-cache"],
        "run": ["run", "--urdf", urdf, "--tip", "b", "--task-axes", "x", "--target", "0.1"],
    }[command]
    code, _, stderr = run_cli_text(*(str(argument) for argument in argv))
    lines = stderr.strip().splitlines()
    assert code == 2 and "Traceback" not in stderr
    assert lines[-1].startswith(f"rled-control {command}: error: malformed URDF '{urdf}'")
    assert "declares the XML entity 'jn'" in lines[-1]


LAUGHS = "".join(
    f"<!ENTITY l{k} '{('&l' + str(k - 1) + ';') * 10 if k else 'ha'}'>" for k in range(9)
)


@pytest.mark.parametrize(
    ("doctype", "declaration", "name", "joint_type"),
    [
        # an attribute default: the XML reader saw type='prismatic', Pinocchio no type at all
        (
            "<!DOCTYPE robot [<!ATTLIST joint type CDATA 'prismatic'>]>",
            "attribute list",
            "joint",
            "",
        ),
        ("<!DOCTYPE robot [<!ENTITY % p 'x'>]>", "parameter entity", "p", "type='revolute'"),
        ("<!DOCTYPE robot [<!ELEMENT robot ANY>]>", "element", "robot", "type='revolute'"),
        ("<!DOCTYPE robot [<!NOTATION n SYSTEM 'n'>]>", "notation", "n", "type='revolute'"),
        # an undeclared %ref; made the XML reader drop undefined entities silently
        ("<!DOCTYPE robot [ %p; ]>", "internal subset", "", "type='revolute'"),
        ("<!DOCTYPE robot []>", "internal subset", "", "type='revolute'"),
        # an external DTD made the XML reader drop undefined entities silently too
        ("<!DOCTYPE robot SYSTEM 'robot.dtd'>", "external DTD", "robot.dtd", "type='revolute'"),
        # a billion laughs: refused at its first declaration, nothing expanded
        (f"<!DOCTYPE robot [{LAUGHS}]>", "entity", "l0", "type='revolute'"),
    ],
    ids=["attlist", "parameter-entity", "element", "notation", "pe-ref", "empty", "dtd", "bomb"],
)
def test_every_dtd_declaration_is_refused_before_pinocchio(
    doctype: str, declaration: str, name: str, joint_type: str
) -> None:
    """What Pinocchio would ignore and an XML reader apply is refused, naming what it is."""
    text = two_links("'j&l8;'" if declaration == "entity" else "'j'", doctype, joint_type)
    with pytest.raises(UrdfDoctypeError) as caught:
        parse_urdf(text, "arm.urdf")
    assert (caught.value.line, caught.value.declaration, caught.value.name) == (
        2,
        declaration,
        name,
    )


def test_a_bare_doctype_and_predefined_entities_are_read_alike(tmp_path: Path) -> None:
    """``<!DOCTYPE robot>``, ``&amp;`` and ``&#65;`` are read, and read alike by both readers."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(two_links("'j&amp;k&lt;&#65;&#x42;'", "<!DOCTYPE robot>"))
    arm = ArmModel.from_urdf(urdf, tip="b", task_axes="x")
    assert arm.joint_names == ("j&k<AB",) == tuple(arm.urdf.joints)
    assert [f.name for f in describe_frames(urdf)] == ["a", "b", "j&k<AB"]


NAME_CHARACTERS = st.characters(
    codec="utf-8", exclude_categories=("Cc", "Cs", "Zs", "Zl", "Zp"), exclude_characters="\x7f"
)


@settings(max_examples=25, deadline=None)
@given(name=st.text(NAME_CHARACTERS, min_size=1, max_size=12))
def test_any_joint_name_is_the_same_to_pinocchio_and_to_the_structure(name: str) -> None:
    """A joint name with XML-special or non-ASCII characters, written escaped: both read it.

    The name is written with the predefined entities (``&amp;``, ``&lt;``, ``&quot;`` ...) and
    its non-ASCII characters as character references (``&#233;``), which both readers expand:
    Pinocchio's joint names equal the structure reader's.
    """
    written = quoteattr(name).encode("ascii", "xmlcharrefreplace").decode("ascii")
    text = two_links(written)
    description = parse_urdf(text, "arm.urdf")
    model = pin.buildModelFromXML(text)
    assert tuple(model.names[1:]) == tuple(description.joints) == (name,)


def test_an_arm_and_its_regressor_parse_the_urdf_once(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """ArmModel + KinematicRegressor(arm) + its geometry: one XML parse, one Pinocchio model.

    (The regressor parsed the arm's text again before; the mesh-error path a third time.)
    """
    xml_parses: list[int] = []
    pinocchio_parses: list[int] = []
    fromstring = ElementTree.fromstring
    build = pin.buildModelFromXML

    def counted_fromstring(*args: object, **kwargs: object) -> ElementTree.Element:
        xml_parses.append(1)
        return fromstring(*args, **kwargs)  # type: ignore[arg-type]

    def counted_build(*args: object, **kwargs: object) -> pin.Model:
        pinocchio_parses.append(1)
        return build(*args, **kwargs)

    monkeypatch.setattr(ElementTree, "fromstring", counted_fromstring)
    monkeypatch.setattr(pin, "buildModelFromXML", counted_build)
    arm = ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes="xy", gravity=(0.0, -9.81, 0.0))
    regressor = KinematicRegressor(arm, cache_dir=tmp_path, backend="python")
    arm.visual_model()
    arm.collision_model()
    assert regressor.n == arm.n == 2
    assert (len(xml_parses), len(pinocchio_parses)) == (1, 1)
