"""The structure of a URDF file, read straight from its XML (no Pinocchio).

Both the arm model (joint types, limits, meshes, inertias) and the kinematic regressor (joint
origins and axes, which Pinocchio folds into frames) read a URDF through :func:`parse_urdf`,
so that a file means the same thing to both. One load reads the file once
(:func:`read_urdf_file`) and parses it once here; :class:`~rled_control.arm.model.ArmModel`
keeps the :class:`UrdfDescription` and the regressor, the inertia checks, the collision
checker and the viewer take it from there. Pinocchio parses the same text once more for the
dynamics (it reads URDF only from text or a file).

The two readers agree on what a file says because :func:`parse_urdf` first refuses what only
one of them would apply (:func:`check_doctype`): a ``<!DOCTYPE>`` with entity, attribute or
other declarations, or one that names an external DTD. Pinocchio's reader (urdfdom on
TinyXML2) reads no DTD, so ``name="&j;"`` would be the joint ``&j;`` to the dynamics and the
joint the entity expands to here. Both readers expand the five predefined entities
(``&amp;`` ...) and character references (``&#65;``) alike.

Why not yourdfpy (0.0.60), measured on this machine: importing it adds 1.7-2.1 s to the
toolkit's imports (trimesh), and ``URDF.load(build_scene_graph=False, load_meshes=False)``
takes 35-38 ms on the Panda and UR5 URDFs against 1.4-1.7 ms here. It keeps an origin only as
a 4×4 matrix (the written ``rpy`` of one UR5 joint does not come back exactly); it falls back
to lxml's recovering parser, so a truncated file loads as the joints before the cut and a
file whose root is not ``<robot>`` as an empty robot; an ``<inertia/>`` without entries reads
as 1 kg·m² on the diagonal (Pinocchio reads 0); NaN and inverted limits, negative rates and
repeated joint names pass; its errors name no element (``could not convert string to float:
'abc'``); and lxml expands internal entities as ElementTree does. Every check here would stay,
on top of it.

A limit written as 0 means "not given", as in the URDF files that write
``<limit lower="0" upper="0" effort="0" velocity="0"/>`` on joints that have none: a joint
whose range, speed or effort were really zero could not move. Such limits are read as
infinite.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from xml.parsers import expat

from rled_control.errors import UrdfDoctypeError, UrdfNotFoundError, UrdfParseError

#: URDF joint types that give one degree of freedom.
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF, as written in the file.

    Attributes:
        name: joint name.
        type: URDF joint type (``revolute``, ``continuous``, ``prismatic``, ``fixed``, ...).
        parent: parent link name.
        child: child link name.
        xyz: ``<origin xyz>``, the child frame's origin in the parent link frame [m].
        rpy: ``<origin rpy>``, roll-pitch-yaw of the child frame [rad].
        axis: ``<axis xyz>`` in the joint frame, as written (``(1, 0, 0)`` when absent).
        lower: lower position limit [rad or m], ``-inf`` where the URDF gives none.
        upper: upper position limit [rad or m], ``+inf`` where the URDF gives none.
        velocity: ``<limit velocity>``, the speed limit [rad/s or m/s], ``+inf`` where the
            URDF gives none (or 0); continuous joints may have one.
        effort: ``<limit effort>``, the torque or force limit [N·m or N], ``+inf`` where the
            URDF gives none (or 0).
        mimic: name of the joint this one mimics, or ``None``.
    """

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: str | None


@dataclass(frozen=True)
class UrdfInertial:
    r"""One link's ``<inertial>``, as written in the file.

    The inertia tensor is about the centre of mass, in the inertial frame (``origin``):

    .. math::

        I = \begin{pmatrix} i_{xx} & i_{xy} & i_{xz} \\ i_{xy} & i_{yy} & i_{yz} \\
            i_{xz} & i_{yz} & i_{zz} \end{pmatrix}.

    Attributes:
        mass: ``<mass value>`` [kg] (0 where absent).
        xyz: ``<origin xyz>``, the centre of mass in the link frame [m].
        rpy: ``<origin rpy>``, roll-pitch-yaw of the inertial frame in the link frame [rad].
        ixx, ixy, ixz, iyy, iyz, izz: the ``<inertia>`` entries [kg·m²] (0 where absent).
    """

    mass: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    ixx: float
    ixy: float
    ixz: float
    iyy: float
    iyz: float
    izz: float

    def inertia_matrix(self) -> tuple[tuple[float, float, float], ...]:
        """The symmetric 3×3 inertia tensor about the centre of mass [kg·m²], row by row."""
        return (
            (self.ixx, self.ixy, self.ixz),
            (self.ixy, self.iyy, self.iyz),
            (self.ixz, self.iyz, self.izz),
        )


@dataclass(frozen=True)
class UrdfMesh:
    """One ``<mesh>`` of a link's ``<visual>`` or ``<collision>`` geometry.

    Attributes:
        link: the link it belongs to.
        kind: ``"visual"`` or ``"collision"``.
        filename: the ``<mesh filename>`` as written (a ``package://``, ``file://`` or plain
            path).
    """

    link: str
    kind: str
    filename: str


@dataclass(frozen=True)
class UrdfDescription:
    """The structural content of a URDF.

    Attributes:
        robot_name: the ``<robot name>``.
        joints: every joint by name, in file order.
        links: every link name, in file order.
        links_with_inertia: links that carry an ``<inertial>`` element.
        inertials: each of those links' ``<inertial>``, in file order.
        mesh_uris: every ``<visual>`` mesh filename, in file order.
        links_with_collision: links that carry at least one ``<collision>`` element.
        collision_mesh_uris: every ``<collision>`` mesh filename, in file order.
        meshes: every ``<visual>`` and ``<collision>`` mesh with its link, link by link in
            file order, a link's visual meshes before its collision meshes.
    """

    robot_name: str
    joints: Mapping[str, UrdfJoint]
    links: tuple[str, ...]
    links_with_inertia: frozenset[str]
    inertials: Mapping[str, UrdfInertial]
    mesh_uris: tuple[str, ...]
    links_with_collision: frozenset[str]
    collision_mesh_uris: tuple[str, ...]
    meshes: tuple[UrdfMesh, ...]


def _floats(text: str | None, what: str, source: str) -> tuple[float, float, float]:
    if text is None:
        return (0.0, 0.0, 0.0)
    try:
        values = tuple(float(token) for token in text.split())
    except ValueError as error:
        raise UrdfParseError(source, f"{what}: cannot read numbers from {text!r}") from error
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UrdfParseError(source, f"{what}: expected 3 finite numbers, got {text!r}")
    return (values[0], values[1], values[2])


def _number(
    element: ElementTree.Element | None,
    attribute: str,
    what: str,
    source: str,
    absent: float = 0.0,
    infinite: bool = False,
) -> float:
    """The attribute as a number, ``absent`` where the element or the attribute is.

    NaN is an error, and so is an infinite value unless ``infinite``.
    """
    text = element.get(attribute) if element is not None else None
    if text is None:
        return absent
    try:
        value = float(text)
    except ValueError as error:
        raise UrdfParseError(source, f"{what}: cannot read a number from {text!r}") from error
    if math.isnan(value) or (math.isinf(value) and not infinite):
        raise UrdfParseError(source, f"{what}: expected a finite number, got {text!r}")
    return value


def _position_limits(
    limit: ElementTree.Element | None, joint_type: str, name: str, source: str
) -> tuple[float, float]:
    if limit is None or joint_type not in ("revolute", "prismatic"):
        return -math.inf, math.inf
    lower = _number(limit, "lower", f"joint '{name}' lower limit", source, -math.inf, True)
    upper = _number(limit, "upper", f"joint '{name}' upper limit", source, math.inf, True)
    if lower == 0.0 and upper == 0.0:  # URDF convention: no limits given
        return -math.inf, math.inf
    if not lower <= upper:
        raise UrdfParseError(
            source, f"joint '{name}' <limit>: lower = {lower:g} must not exceed upper = {upper:g}"
        )
    return lower, upper


def _rate_limit(limit: ElementTree.Element | None, attribute: str, name: str, source: str) -> float:
    """``velocity`` or ``effort`` of a ``<limit>``: +inf where absent or 0; < 0 is an error."""
    value = _number(limit, attribute, f"joint '{name}' {attribute} limit", source)
    if value < 0.0:
        raise UrdfParseError(
            source, f"joint '{name}' {attribute} limit is {value:g}; it must be >= 0 (0: none)"
        )
    return value if value > 0.0 else math.inf


def _inertial(element: ElementTree.Element, link: str, source: str) -> UrdfInertial:
    origin = element.find("origin")
    inertia = element.find("inertia")
    values = {
        key: _number(inertia, key, f"link '{link}' inertia {key}", source)
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    }
    return UrdfInertial(
        mass=_number(element.find("mass"), "value", f"link '{link}' mass", source),
        xyz=_floats(
            origin.get("xyz") if origin is not None else None, f"link '{link}' inertial xyz", source
        ),
        rpy=_floats(
            origin.get("rpy") if origin is not None else None, f"link '{link}' inertial rpy", source
        ),
        **values,
    )


def read_urdf_file(path: str | os.PathLike[str]) -> tuple[Path, str]:
    """The absolute path and the text of a URDF file (XML text, read as UTF-8).

    Raises:
        UrdfNotFoundError: no such file, or the path is a folder.
        UrdfParseError: the file is not UTF-8 text (a binary file, say).
    """
    urdf_path = Path(path).expanduser()
    if urdf_path.is_dir():
        raise UrdfNotFoundError(str(urdf_path), "is a folder, not a URDF file")
    if not urdf_path.is_file():
        raise UrdfNotFoundError(str(urdf_path))
    data = urdf_path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise UrdfParseError(
            str(urdf_path),
            f"not UTF-8 text (byte {data[error.start]:#04x} at offset {error.start}); a URDF "
            "is an XML text file",
        ) from None
    return urdf_path.resolve(), text


class _DoctypeSeen(Exception):
    """Stops :func:`check_doctype`'s pass at the first thing it refuses or at the root."""


def check_doctype(text: str, source: str = "<urdf>") -> None:
    """Refuse a ``<!DOCTYPE>`` that Pinocchio's reader and :func:`parse_urdf` would read apart.

    A DOCTYPE with an internal subset (``[...]``: entity, attribute-list, element or notation
    declarations, parameter-entity references) or with an external DTD (``SYSTEM``/``PUBLIC``)
    is refused; a bare ``<!DOCTYPE robot>`` is not. The pass stops at the first declaration,
    before any entity is expanded (an XML bomb costs nothing), or at the root element. Text
    that is not well-formed before its root is left to the parser to report.

    Raises:
        UrdfDoctypeError: naming the file, the line and the first declaration (the entity's
            name for an entity).
    """
    parser = expat.ParserCreate()
    subset_lines: list[int] = []  # the DOCTYPE's line, when it has an internal subset
    refused: list[UrdfDoctypeError] = []

    def refuse(declaration: str, name: str) -> None:
        refused.append(UrdfDoctypeError(source, parser.CurrentLineNumber, declaration, name))
        raise _DoctypeSeen

    def doctype(
        name: str, system_id: str | None, public_id: str | None, has_internal_subset: int
    ) -> None:
        if system_id is not None or public_id is not None:
            refuse("external DTD", system_id or public_id or "")
        if has_internal_subset:
            subset_lines.append(parser.CurrentLineNumber)

    def entity(name: str, is_parameter: int, *_: object) -> None:
        refuse("parameter entity" if is_parameter else "entity", name)

    def end_doctype() -> None:
        if subset_lines:
            refuse("internal subset", "")

    def root(*_: object) -> None:
        raise _DoctypeSeen

    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    parser.AttlistDeclHandler = lambda element, *_: refuse("attribute list", element)
    parser.ElementDeclHandler = lambda name, *_: refuse("element", name)
    parser.NotationDeclHandler = lambda name, *_: refuse("notation", name)
    parser.EndDoctypeDeclHandler = end_doctype
    parser.StartElementHandler = root
    try:
        parser.Parse(text, True)
    except _DoctypeSeen:
        pass
    except expat.ExpatError:
        if subset_lines and not refused:  # a subset the parser gave up on (an undeclared %ref;)
            refused.append(UrdfDoctypeError(source, subset_lines[0], "internal subset", ""))
    if refused:
        raise refused[0]


def parse_urdf(text: str, source: str = "<urdf>") -> UrdfDescription:
    """Parse URDF text.

    Args:
        text: the URDF's XML.
        source: where it came from (a file name), for error messages.

    Raises:
        UrdfDoctypeError: a ``<!DOCTYPE>`` with declarations or an external DTD
            (:func:`check_doctype`).
        UrdfParseError: malformed XML (with the parser's message and position), a root other
            than ``<robot>``, a joint without name, type, parent or child, a joint defined
            twice, an origin or axis that is not three finite numbers, a limit, mass or
            inertia entry that is not a number, a negative velocity or effort limit, or a
            lower position limit above the upper one.
    """
    check_doctype(text, source)
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise UrdfParseError(source, f"XML parser: {error}") from error
    if root.tag != "robot":
        raise UrdfParseError(source, f"root element is <{root.tag}>, expected <robot>")
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        name = element.get("name")
        joint_type = element.get("type")
        parent = element.find("parent")
        child = element.find("child")
        if not name or not joint_type or parent is None or child is None:
            raise UrdfParseError(
                source, f"joint {name!r} lacks a name, a type, a <parent> or a <child> element"
            )
        if name in joints:
            raise UrdfParseError(source, f"joint '{name}' is defined twice")
        origin = element.find("origin")
        origin_xyz = origin.get("xyz") if origin is not None else None
        origin_rpy = origin.get("rpy") if origin is not None else None
        axis = element.find("axis")
        limit = element.find("limit")
        lower, upper = _position_limits(limit, joint_type, name, source)
        mimic = element.find("mimic")
        joints[name] = UrdfJoint(
            name=name,
            type=joint_type,
            parent=parent.get("link", ""),
            child=child.get("link", ""),
            xyz=_floats(origin_xyz, f"joint '{name}' xyz", source),
            rpy=_floats(origin_rpy, f"joint '{name}' rpy", source),
            axis=(
                _floats(axis.get("xyz"), f"joint '{name}' axis", source)
                if axis is not None and axis.get("xyz") is not None
                else (1.0, 0.0, 0.0)
            ),
            lower=lower,
            upper=upper,
            velocity=_rate_limit(limit, "velocity", name, source),
            effort=_rate_limit(limit, "effort", name, source),
            mimic=mimic.get("joint") if mimic is not None else None,
        )
    link_elements = root.findall("link")
    inertials = {
        link.get("name", ""): _inertial(inertial, link.get("name", ""), source)
        for link in link_elements
        if (inertial := link.find("inertial")) is not None
    }
    return UrdfDescription(
        robot_name=root.get("name", ""),
        joints=MappingProxyType(joints),
        links=tuple(link.get("name", "") for link in link_elements),
        links_with_inertia=frozenset(inertials),
        inertials=MappingProxyType(inertials),
        mesh_uris=tuple(
            mesh.get("filename", "") for mesh in root.findall("link/visual/geometry/mesh")
        ),
        links_with_collision=frozenset(
            link.get("name", "") for link in link_elements if link.find("collision") is not None
        ),
        collision_mesh_uris=tuple(
            mesh.get("filename", "") for mesh in root.findall("link/collision/geometry/mesh")
        ),
        meshes=tuple(
            UrdfMesh(link.get("name", ""), kind, mesh.get("filename", ""))
            for link in link_elements
            for kind in ("visual", "collision")
            for mesh in link.findall(f"{kind}/geometry/mesh")
        ),
    )
