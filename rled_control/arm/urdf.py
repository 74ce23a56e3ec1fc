"""The structure of a URDF file, read straight from its XML (no Pinocchio).

Both the arm model (joint types, limits, meshes, inertias) and the kinematic regressor (joint
origins and axes, which Pinocchio folds into frames) read a URDF through :func:`parse_urdf`,
so that a file means the same thing to both.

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

from rled_control.errors import UrdfNotFoundError, UrdfParseError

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
    """

    robot_name: str
    joints: Mapping[str, UrdfJoint]
    links: tuple[str, ...]
    links_with_inertia: frozenset[str]
    inertials: Mapping[str, UrdfInertial]
    mesh_uris: tuple[str, ...]
    links_with_collision: frozenset[str]
    collision_mesh_uris: tuple[str, ...]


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


def parse_urdf(text: str, source: str = "<urdf>") -> UrdfDescription:
    """Parse URDF text.

    Args:
        text: the URDF's XML.
        source: where it came from (a file name), for error messages.

    Raises:
        UrdfParseError: malformed XML (with the parser's message and position), a root other
            than ``<robot>``, a joint without name, type, parent or child, a joint defined
            twice, an origin or axis that is not three finite numbers, a limit, mass or
            inertia entry that is not a number, a negative velocity or effort limit, or a
            lower position limit above the upper one.
    """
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
    )
