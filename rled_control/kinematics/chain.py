r"""The serial chain base → tip of a URDF, as the kinematic regressor needs it.

The chain is read from the URDF's structure (:mod:`rled_control.arm.urdf`), not from
Pinocchio, which folds fixed joints into frames and so loses their origins as separate
quantities. Each joint ``k`` on the path from the root link to the tip contributes

.. math::

    T_k = \operatorname{Trans}(p_k)\,\operatorname{Rot}(R_k)\,\operatorname{Motion}_k(q_k),

with :math:`p_k` the ``<origin xyz>``, :math:`R_k` the rotation of ``<origin rpy>`` and the
motion a rotation about, or a translation along, the unit ``<axis>``; fixed and locked joints
have a constant motion. The tip position is the translation of :math:`\prod_k T_k`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rled_control.arm.urdf import UrdfDescription, UrdfJoint, parse_urdf
from rled_control.errors import (
    InvalidParameterError,
    InvalidTaskAxesError,
    UnknownFrameError,
    UnknownJointError,
    UnsupportedChainError,
)

#: Task axis letter -> component of the base-frame position.
AXIS_INDEX: Mapping[str, int] = {"x": 0, "y": 1, "z": 2}
#: Component letters of a translation, in order.
COMPONENTS = ("x", "y", "z")

Motion = Literal["revolute", "prismatic", "fixed"]

#: Constant rotation entries closer than this to 0 or ±1 are taken as exactly 0 or ±1
#: (``cos(pi/2)`` in floating point is 6e-17); this keeps aligned chains sparse.
SNAP_TOLERANCE = 1e-15


class ClosedChainError(UnsupportedChainError):
    """A link is the child of several joints: the URDF describes a closed kinematic chain.

    Attributes:
        link: the link with several parents.
        joints: the joints whose child it is.
    """

    def __init__(self, link: str, joints: Sequence[str]) -> None:
        self.link = link
        self.joints = tuple(joints)
        super().__init__(
            f"link '{link}' is the child of several joints {list(self.joints)}: the URDF "
            "describes a closed kinematic chain, and only serial chains (trees) are supported"
        )


class MimicJointError(UnsupportedChainError):
    """A mimic joint lies, unlocked, on the chain to the tip.

    Attributes:
        joint: the mimic joint.
        mimicked: the joint it copies.
    """

    def __init__(self, joint: str, mimicked: str) -> None:
        self.joint = joint
        self.mimicked = mimicked
        super().__init__(
            f"joint '{joint}' on the chain mimics joint '{mimicked}'; mimic joints are not "
            "supported on the chain: lock it (locked_joints) or choose another tip"
        )


class UnreachableTipError(UnsupportedChainError):
    """The tip cannot be reached from the base link through joints.

    Attributes:
        tip: the requested tip frame.
        base: the base (root) link of the URDF's kinematic tree.
        tip_root: the link the tip's own tree starts from.
    """

    def __init__(self, tip: str, base: str, tip_root: str) -> None:
        self.tip = tip
        self.base = base
        self.tip_root = tip_root
        super().__init__(
            f"tip '{tip}' is not reachable from the base link '{base}' through joints: it "
            f"belongs to a separate tree rooted at '{tip_root}'"
        )


@dataclass(frozen=True)
class ChainJoint:
    """One joint on the path from the base to the tip.

    Attributes:
        name: the URDF joint name.
        urdf_type: its URDF type (``revolute``, ``continuous``, ``prismatic``, ``fixed``).
        parent: parent link.
        child: child link.
        origin_xyz: translation of ``<origin xyz>`` in the parent link frame [m].
        origin_rotation: rotation matrix of ``<origin rpy>``, row-major 3×3.
        axis: unit joint axis in the joint frame (``(1, 0, 0)`` for fixed joints).
        motion: ``"revolute"`` (revolute or continuous), ``"prismatic"``, or ``"fixed"``
            (fixed joints and locked moving joints).
        index: position of the joint in the joint vector ``q``, ``None`` unless moving.
        locked_value: the value a locked joint keeps [rad or m], else ``None``.
    """

    name: str
    urdf_type: str
    parent: str
    child: str
    origin_xyz: tuple[float, float, float]
    origin_rotation: tuple[tuple[float, float, float], ...]
    axis: tuple[float, float, float]
    motion: Motion
    index: int | None
    locked_value: float | None


@dataclass(frozen=True)
class SerialChain:
    """The path base → tip of a URDF and the joint vector it is driven by.

    Attributes:
        base: the root link of the URDF.
        tip: the requested tip frame (a link or a joint name).
        tip_link: the link whose origin is the tip (a joint tip names its child link).
        joints: the joints from the base to the tip, in order, fixed ones included.
        joint_names: the joint vector, one angle [rad] or displacement [m] per entry. It
            holds every moving joint of the path and, when given by the caller, possibly
            joints off the path (their Jacobian columns are zero).
        task_axes: base-frame axes of the task position, e.g. ``"xy"``.
        task_axis_indices: components of the base-frame position kept (x=0, y=1, z=2).
    """

    base: str
    tip: str
    tip_link: str
    joints: tuple[ChainJoint, ...]
    joint_names: tuple[str, ...]
    task_axes: str
    task_axis_indices: tuple[int, ...]

    @property
    def n(self) -> int:
        """Length of the joint vector."""
        return len(self.joint_names)

    @property
    def m(self) -> int:
        """Number of task axes."""
        return len(self.task_axis_indices)

    def translation_names(self) -> tuple[str, ...]:
        """Every translation component of the path, ``<joint>.x|y|z``, in chain order."""
        return tuple(f"{joint.name}.{axis}" for joint in self.joints for axis in COMPONENTS)

    def nonzero_translation_names(self) -> tuple[str, ...]:
        """The translation components that are nonzero in the URDF, in chain order."""
        return tuple(
            f"{joint.name}.{axis}"
            for joint in self.joints
            for axis, value in zip(COMPONENTS, joint.origin_xyz, strict=True)
            if value != 0.0
        )

    def translation_value(self, name: str) -> float:
        """The URDF value of the translation component ``<joint>.x|y|z`` [m]."""
        joint_name, _, axis = name.rpartition(".")
        for joint in self.joints:
            if joint.name == joint_name and axis in AXIS_INDEX:
                return joint.origin_xyz[AXIS_INDEX[axis]]
        raise InvalidParameterError(
            "parameter", name, f"must be one of {list(self.translation_names())}"
        )


def parse_task_axes(task_axes: str) -> tuple[int, ...]:
    """Indices of the task axes, e.g. ``"xy"`` → ``(0, 1)``.

    Raises:
        InvalidTaskAxesError: empty, an unknown letter, or a repeated axis.
    """
    if not isinstance(task_axes, str) or not task_axes:
        raise InvalidTaskAxesError(
            str(task_axes), "give a non-empty string of distinct letters from 'xyz', e.g. 'xy'"
        )
    for axis in task_axes:
        if axis not in AXIS_INDEX:
            raise InvalidTaskAxesError(
                task_axes, f"unknown axis {axis!r}; valid axes are 'x', 'y' and 'z'"
            )
    if len(set(task_axes)) != len(task_axes):
        raise InvalidTaskAxesError(task_axes, "an axis is repeated; give each axis at most once")
    return tuple(AXIS_INDEX[axis] for axis in task_axes)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    r"""Rotation of URDF ``rpy`` (fixed axes x, y, z): :math:`R_z(y) R_y(p) R_x(r)`."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_rotation(axis: Sequence[float], angle: float) -> np.ndarray:
    r"""Rotation by ``angle`` about the unit ``axis`` (Rodrigues).

    .. math:: R = \cos\varphi\, I + \sin\varphi\, [u]_\times + (1 - \cos\varphi)\, u u^T
    """
    u = np.asarray(axis, dtype=float)
    skew = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    c, s = math.cos(angle), math.sin(angle)
    return c * np.eye(3) + s * skew + (1.0 - c) * np.outer(u, u)


def snap(matrix: np.ndarray) -> np.ndarray:
    """Entries within :data:`SNAP_TOLERANCE` of 0 or ±1 set to exactly 0 or ±1."""
    out = np.array(matrix, dtype=float)
    out[np.abs(out) < SNAP_TOLERANCE] = 0.0
    out[np.abs(out - 1.0) < SNAP_TOLERANCE] = 1.0
    out[np.abs(out + 1.0) < SNAP_TOLERANCE] = -1.0
    return out


def _tree_size(root: str, children: Mapping[str, list[str]]) -> int:
    size, stack, seen = 0, [root], set()
    while stack:
        link = stack.pop()
        if link in seen:
            continue
        seen.add(link)
        size += 1
        stack.extend(children.get(link, ()))
    return size


def parse_chain(
    urdf_text: str,
    tip: str,
    task_axes: str = "xyz",
    locked_joints: Mapping[str, float] | None = None,
    joint_names: Sequence[str] | None = None,
    source: str = "<urdf>",
) -> SerialChain:
    """Walk a URDF's text from its root link to ``tip`` (:func:`chain_of_description`).

    Args:
        urdf_text: the URDF's XML, parsed here (:func:`~rled_control.arm.urdf.parse_urdf`).
        tip: as :func:`chain_of_description`.
        task_axes: as :func:`chain_of_description`.
        locked_joints: as :func:`chain_of_description`.
        joint_names: as :func:`chain_of_description`.
        source: the URDF's file name, for messages.

    Raises:
        UrdfParseError: malformed XML or joint element.
        UnknownFrameError, UnknownJointError, UnsupportedChainError, InvalidTaskAxesError:
            as :func:`chain_of_description`.
    """
    return chain_of_description(
        parse_urdf(urdf_text, source), tip, task_axes, locked_joints, joint_names
    )


def chain_of_description(
    description: UrdfDescription,
    tip: str,
    task_axes: str = "xyz",
    locked_joints: Mapping[str, float] | None = None,
    joint_names: Sequence[str] | None = None,
) -> SerialChain:
    """Walk a parsed URDF from its root link to ``tip``.

    Args:
        description: the URDF's structure, as parsed once on loading (e.g.
            ``ArmModel.urdf``).
        tip: a link name, or a joint name (the tip is then its child link's origin). A name
            that is both a link and a joint means the link.
        task_axes: base-frame axes of the task position, e.g. ``"xy"``.
        locked_joints: joint → value [rad or m]; a locked joint on the path is constant.
            Entries off the path are accepted and ignored.
        joint_names: the joint vector to use (e.g. ``ArmModel.joint_names``); by default the
            unlocked moving joints of the path, base first. It must contain every unlocked
            moving joint of the path; other moving joints it names get zero columns.

    Raises:
        UnknownFrameError: ``tip`` is neither a link nor a joint (lists the valid ones).
        UnknownJointError: a locked or listed joint does not exist.
        ClosedChainError, MimicJointError, UnreachableTipError: unsupported structure.
        UnsupportedChainError: a floating/planar joint on the path, a zero axis, or a joint
            vector that does not match the chain.
        InvalidTaskAxesError: malformed ``task_axes``.
    """
    axes = parse_task_axes(task_axes)
    links, joints = list(description.links), dict(description.joints)
    locked = {name: float(value) for name, value in (locked_joints or {}).items()}
    for name, value in locked.items():
        if name not in joints:
            raise UnknownJointError(name, list(joints), what="locked joint")
        if not math.isfinite(value):
            raise UnsupportedChainError(f"locked joint '{name}' has non-finite value {value!r}")

    parents_of: dict[str, list[str]] = {}
    children_of: dict[str, list[str]] = {}
    for joint in joints.values():
        parents_of.setdefault(joint.child, []).append(joint.name)
        children_of.setdefault(joint.parent, []).append(joint.child)
    for link, parent_joints in parents_of.items():
        if len(parent_joints) > 1:
            raise ClosedChainError(link, parent_joints)

    if tip in links:
        tip_link = tip
    elif tip in joints:
        tip_link = joints[tip].child
    else:
        raise UnknownFrameError(tip, [*links, *joints], what="tip frame")

    all_links = list(dict.fromkeys([*links, *(j.parent for j in joints.values()), *parents_of]))
    roots = [link for link in all_links if link not in parents_of]
    if not roots:
        raise ClosedChainError(all_links[0] if all_links else tip_link, list(joints))
    base = max(roots, key=lambda root: _tree_size(root, children_of))

    path: list[UrdfJoint] = []
    link, seen = tip_link, {tip_link}
    while link in parents_of:
        joint = joints[parents_of[link][0]]
        path.append(joint)
        link = joint.parent
        if link in seen:
            raise ClosedChainError(link, [j.name for j in path])
        seen.add(link)
    if link != base:
        raise UnreachableTipError(tip, base, link)
    path.reverse()

    moving_types = ("revolute", "continuous", "prismatic")
    path_moving = [j.name for j in path if j.type in moving_types and j.name not in locked]
    if not path_moving:
        raise UnsupportedChainError(
            f"the chain from the base '{base}' to '{tip}' has no unlocked moving joint "
            f"(joints {[j.name for j in path]}); choose a tip further along a moving chain"
        )
    if joint_names is None:
        vector = tuple(path_moving)
    else:
        vector = tuple(joint_names)
        for name in vector:
            if name not in joints:
                raise UnknownJointError(name, list(joints), what="joint vector entry")
            if joints[name].type not in moving_types:
                raise UnsupportedChainError(
                    f"joint vector entry '{name}' is a {joints[name].type} joint; only "
                    f"{list(moving_types)} joints have a coordinate"
                )
        missing = [name for name in path_moving if name not in vector]
        if missing:
            raise UnsupportedChainError(
                f"moving joints {missing} on the chain to '{tip}' are neither in the joint "
                f"vector {list(vector)} nor locked"
            )
        if len(set(vector)) != len(vector):
            raise UnsupportedChainError(f"joint vector {list(vector)} repeats a joint")
    index_of = {name: i for i, name in enumerate(vector)}

    chain_joints: list[ChainJoint] = []
    for joint in path:
        if joint.type not in (*moving_types, "fixed"):
            raise UnsupportedChainError(
                f"joint '{joint.name}' on the chain to '{tip}' is of type '{joint.type}'; "
                "supported types are revolute, continuous, prismatic and fixed"
            )
        motion: Motion = "fixed"
        axis = (1.0, 0.0, 0.0)
        locked_value = None
        if joint.type in moving_types:
            norm = math.sqrt(sum(a * a for a in joint.axis))
            if norm == 0.0:
                raise UnsupportedChainError(f"joint '{joint.name}' has a zero axis")
            axis = (joint.axis[0] / norm, joint.axis[1] / norm, joint.axis[2] / norm)
            if joint.name in locked:
                locked_value = locked[joint.name]
            else:
                if joint.mimic is not None:
                    raise MimicJointError(joint.name, joint.mimic)
                motion = "prismatic" if joint.type == "prismatic" else "revolute"
        rotation = snap(rpy_matrix(*joint.rpy))
        chain_joints.append(
            ChainJoint(
                name=joint.name,
                urdf_type=joint.type,
                parent=joint.parent,
                child=joint.child,
                origin_xyz=joint.xyz,
                origin_rotation=tuple(
                    (float(r[0]), float(r[1]), float(r[2])) for r in rotation.tolist()
                ),
                axis=axis,
                motion=motion,
                index=index_of.get(joint.name) if motion != "fixed" else None,
                locked_value=locked_value,
            )
        )
    return SerialChain(
        base=base,
        tip=tip,
        tip_link=tip_link,
        joints=tuple(chain_joints),
        joint_names=vector,
        task_axes=task_axes,
        task_axis_indices=axes,
    )
