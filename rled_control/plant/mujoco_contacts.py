"""Self-contact in the MuJoCo model: the geoms' links, the excluded pairs, the contact settings.

With ``contacts`` on, :func:`~rled_control.plant.mujoco_model.build_mujoco_model` lets the
URDF's ``<collision>`` geometry collide except on the same body or between adjacent bodies (one
moving joint apart), the rule of :mod:`rled_control.arm.collision`, and except the
``ignored_pairs`` (URDF link names) (:func:`_exclude_pairs`). Each geom is named
``<link>#<index>`` (:data:`GEOM_NAME_SEPARATOR`; its URDF link: the importer merges fixed
links' geoms into one body), so that a contact is reported by the URDF links that touch
(:func:`_geom_link`). Contacts are stiffer than MuJoCo's defaults (:data:`CONTACT_TIMECONST`,
:data:`CONTACT_IMPEDANCE`), for the plant's fine step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = ["CONTACT_IMPEDANCE", "CONTACT_TIMECONST", "GEOM_NAME_SEPARATOR"]

#: Time constant of MuJoCo's soft contact (``solref``, critically damped) [s]. MuJoCo's default,
#: 0.02 s, suits its 2 ms step; the plant steps at 0.1 ms and an arm driven into itself by its
#: motors sank 19 mm into the other link with it (tests/test_mujoco_contacts.py's scenario). At 1
#: ms the deepest penetration there is 1.0 mm, most of it during the impact, and the contact
#: stays stable. MuJoCo lengthens it to 2 time steps when the step is longer than 0.5 ms.
CONTACT_TIMECONST = 1e-3
#: MuJoCo's contact impedance (``solimp``: d from 0.99 to 0.999 over the first 1 mm of
#: penetration): the fraction of the constraint force that is not softened; MuJoCo's default
#: (0.9, 0.95, 0.001) lets a contact yield five to ten times as much under a steady push.
CONTACT_IMPEDANCE = (0.99, 0.999, 0.001, 0.5, 2.0)
#: Between a geom's URDF link name and its index in the link (the geom names MuJoCo gets).
GEOM_NAME_SEPARATOR = "#"


def _geom_link(model: Any, geom: int) -> str:
    """The URDF link of a geom: from its name (``mujoco_model._prepared_urdf``), else its body's."""
    name = str(model.geom(geom).name)
    if GEOM_NAME_SEPARATOR in name:
        return name.rsplit(GEOM_NAME_SEPARATOR, 1)[0]
    return str(model.body(int(model.geom_bodyid[geom])).name)


def _moving_parent(body: Any, moving: set[str]) -> str:
    """The nearest ancestor of ``body`` with a moving joint, or ``world`` (after merging)."""
    parent = body.parent
    while parent.name != "world" and not any(j.name in moving for j in parent.joints):
        parent = parent.parent
    return str(parent.name)


def _exclude_pairs(spec: Any, arm: ArmModel, ignored_pairs: tuple[tuple[str, str], ...]) -> None:
    """Exclude adjacent bodies (a moving body and its moving parent) and ``ignored_pairs``.

    MuJoCo never collides geoms of one body (the fixed links merged into it) and its parent
    filter leaves out a body and its parent; the explicit ``exclude`` also covers the bodies
    hanging from the world, which that filter does not.
    """
    moving = set(arm.joint_names)
    body_of_joint = {0: "world"}
    excluded: set[frozenset[str]] = set()
    for joint in spec.joints:
        if joint.name not in moving:
            continue
        body = joint.parent
        body_of_joint[arm.joint_names.index(joint.name) + 1] = str(body.name)
        parent = _moving_parent(body, moving)
        excluded.add(frozenset((parent, str(body.name))))
        spec.add_exclude(bodyname1=parent, bodyname2=body.name)
    link_joint = {
        frame.name: int(frame.parentJoint)
        for frame in arm.pinocchio_model.frames
        if frame.name != "universe"
    }
    for first, second in ignored_pairs:
        a = body_of_joint.get(link_joint.get(first, -1))
        b = body_of_joint.get(link_joint.get(second, -1))
        if a is not None and b is not None and a != b and frozenset((a, b)) not in excluded:
            spec.add_exclude(bodyname1=a, bodyname2=b)
            excluded.add(frozenset((a, b)))


def _contact_pairs(model: Any) -> int:
    """The geom pairs of different, non-adjacent, non-excluded bodies that may collide."""
    excluded = {int(signature) for signature in model.exclude_signature}
    colliding = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    count = 0
    for i, first in enumerate(colliding):
        for second in colliding[i + 1 :]:
            a, b = int(model.geom_bodyid[first]), int(model.geom_bodyid[second])
            if a == b or model.body_parentid[a] == b or model.body_parentid[b] == a:
                continue
            low, high = min(a, b), max(a, b)
            if (low << 16) + high in excluded:
                continue
            count += 1
    return count
