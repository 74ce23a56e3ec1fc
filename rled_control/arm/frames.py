"""The frames of a URDF that may serve as tip: the tree's links and joints, and their chains."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from rled_control.arm.urdf import MOVING_JOINT_TYPES, UrdfDescription, parse_urdf, read_urdf_file


def find_frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame ``name`` in a Pinocchio model, preferring the link (BODY) frame.

    A URDF may give a link and a joint the same name; the link is then the tip.
    """
    matches = [index for index, frame in enumerate(model.frames) if frame.name == name]
    if not matches:
        raise KeyError(name)
    bodies = [index for index in matches if model.frames[index].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


@dataclass(frozen=True)
class FrameInfo:
    """A frame of a URDF that may serve as tip.

    Attributes:
        name: the link or joint name.
        kind: ``"link"`` or ``"joint"``.
        dof: number of moving (revolute, continuous, prismatic) joints from the base to it.
        leaf: whether it is a link that is no joint's parent (an end of the kinematic tree).
        chain: the moving joints from the base to it, base first.
    """

    name: str
    kind: str
    dof: int
    leaf: bool
    chain: tuple[str, ...]


def frames_of_description(description: UrdfDescription) -> tuple[FrameInfo, ...]:
    """Every link and joint of a parsed URDF, with the moving chain that leads to it."""
    joint_of_child = {joint.child: joint for joint in description.joints.values()}
    parents = {joint.parent for joint in description.joints.values()}

    def chain_to_link(link: str) -> tuple[str, ...]:
        moving: list[str] = []
        seen: set[str] = set()
        while link in joint_of_child and link not in seen:
            seen.add(link)
            joint = joint_of_child[link]
            if joint.type in MOVING_JOINT_TYPES:
                moving.append(joint.name)
            link = joint.parent
        return tuple(reversed(moving))

    frames: list[FrameInfo] = []
    for link in description.links:
        chain = chain_to_link(link)
        frames.append(FrameInfo(link, "link", len(chain), link not in parents, chain))
    for joint in description.joints.values():
        chain = chain_to_link(joint.child)
        frames.append(FrameInfo(joint.name, "joint", len(chain), False, chain))
    return tuple(frames)


def describe_frames(path: str | os.PathLike[str]) -> tuple[FrameInfo, ...]:
    """Every link and joint of a URDF file, with the moving chain that leads to it.

    Raises:
        UrdfNotFoundError: the file does not exist (or is a folder).
        UrdfParseError: the URDF is malformed or not text.
    """
    _, text = read_urdf_file(path)
    return frames_of_description(parse_urdf(text, str(Path(path).expanduser())))
