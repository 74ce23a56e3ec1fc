r"""The chain base → tip of a Pinocchio model: every other joint locked, the model reduced.

A joint stays a degree of freedom when it lies on the path from the base to the tip, has one
DOF (revolute, continuous or prismatic) and is not named in ``locked_joints``; every other
joint is locked, a 1-DOF one at its requested value (0 when not named), and folded into the
body it hangs from by ``pin.buildReducedModel``. A continuous joint locked at angle
:math:`\varphi` keeps the configuration :math:`(\cos\varphi, \sin\varphi)`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from rled_control.arm.frames import find_frame_id
from rled_control.errors import UnknownJointError, UnsupportedChainError


@dataclass(frozen=True)
class ChainReduction:
    """The reduced model of one chain and how it was reduced.

    Attributes:
        model: the reduced Pinocchio model (a copy of the full one when nothing is locked).
        lock_ids: the locked joints' indices in the full model.
        q_reference: the full model's configuration the locked joints keep, shape (nq,).
        locked_joints: every locked 1-DOF joint's name and value [rad or m].
    """

    model: pin.Model
    lock_ids: tuple[int, ...]
    q_reference: np.ndarray
    locked_joints: Mapping[str, float]


def chain_joint_ids(model: pin.Model, frame_id: int) -> set[int]:
    """The joints of ``model`` on the path from the base to the frame ``frame_id``."""
    joint_id = model.frames[frame_id].parentJoint
    chain: set[int] = set()
    while joint_id > 0:
        chain.add(joint_id)
        joint_id = model.parents[joint_id]
    return chain


def reduce_to_chain(
    full_model: pin.Model, tip: str, locked_joints: Mapping[str, float] | None
) -> ChainReduction:
    """Lock every joint off the chain base → ``tip`` and those named; reduce the model.

    Args:
        full_model: the Pinocchio model of the whole URDF.
        tip: a frame of ``full_model`` (a link preferred over a joint of the same name).
        locked_joints: joint name → value [rad or m] to lock; other joints off the chain are
            locked at 0.

    Raises:
        UnknownJointError: a locked joint is not in the model (lists the joints).
        UnsupportedChainError: a locked joint's value is not finite.
    """
    requested = dict(locked_joints or {})
    lockable = [name for name in full_model.names[1:]]
    for name, value in requested.items():
        if name not in lockable:
            raise UnknownJointError(name, lockable, what="locked joint")
        if not math.isfinite(float(value)):
            raise UnsupportedChainError(f"locked joint '{name}' has non-finite value {value!r}")

    chain = chain_joint_ids(full_model, find_frame_id(full_model, tip))
    q_reference = pin.neutral(full_model)
    lock_ids: list[int] = []
    locked: dict[str, float] = {}
    for joint_id in range(1, full_model.njoints):
        name = full_model.names[joint_id]
        joint = full_model.joints[joint_id]
        single_dof = joint.nv == 1
        keep = joint_id in chain and single_dof and name not in requested
        if keep:
            continue
        lock_ids.append(joint_id)
        if single_dof:
            value = float(requested.get(name, 0.0))
            locked[name] = value
            if joint.nq == 2:
                q_reference[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
            else:
                q_reference[joint.idx_q] = value
    model = (
        pin.buildReducedModel(full_model, list(lock_ids), q_reference)
        if lock_ids
        else (full_model.copy())
    )
    return ChainReduction(model, tuple(lock_ids), q_reference, MappingProxyType(locked))
