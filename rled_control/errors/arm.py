"""Errors and warnings of the arm: its URDF, frames, joints, task axes, chain, reach, inertias.

And a start in self-collision (:class:`StartCollisionWarning`).
"""

from __future__ import annotations

from collections.abc import Sequence

from rled_control.errors.base import (
    RLEDControlError,
    RLEDControlWarning,
    _listing,
    _MessageKeyError,
)

__all__ = [
    "InertiaWarning",
    "InvalidTaskAxesError",
    "StartCollisionWarning",
    "StationaryTipError",
    "UnknownFrameError",
    "UnknownJointError",
    "UnreachableTargetError",
    "UnsupportedChainError",
    "UrdfDoctypeError",
    "UrdfNotFoundError",
    "UrdfParseError",
]


class UrdfNotFoundError(RLEDControlError, FileNotFoundError):
    """The URDF file does not exist, or the path names a folder (``reason`` says which)."""

    def __init__(self, path: str, reason: str = "not found") -> None:
        self.path = path
        self.reason = reason
        if reason == "not found":
            super().__init__(f"URDF file not found: '{path}'")
        else:
            super().__init__(f"URDF file '{path}': {reason}")


class UrdfParseError(RLEDControlError, ValueError):
    """The URDF could not be parsed; carries the parser's own message."""

    def __init__(self, path: str, parser_message: str) -> None:
        self.path = path
        self.parser_message = parser_message
        super().__init__(f"malformed URDF '{path}': {parser_message}")


class UrdfDoctypeError(UrdfParseError):
    """A URDF whose ``<!DOCTYPE>`` declares entities or attributes, or names an external DTD.

    Pinocchio's URDF reader (urdfdom, on TinyXML2) reads no DTD: ``&name;`` stays literal
    text and no declared default attribute is applied, while an XML reader applies them, so
    the same file would name different joints and links to the dynamics and to the
    structure; entity expansion is also how an XML bomb grows. Such a file is refused before
    either reader sees it.

    Attributes:
        line: the line of the ``<!DOCTYPE>`` or of its first declaration.
        declaration: what the DOCTYPE holds: ``"entity"``, ``"parameter entity"``,
            ``"attribute list"``, ``"element"``, ``"notation"``, ``"external DTD"`` or
            ``"internal subset"`` (a subset with no declaration before an error).
        name: the entity's, element's or notation's name, or the external DTD's address.
    """

    def __init__(self, path: str, line: int, declaration: str, name: str) -> None:
        self.line = line
        self.declaration = declaration
        self.name = name
        if declaration in ("entity", "parameter entity"):
            reference = f"'&{name};'" if declaration == "entity" else f"'%{name};'"
            what = f"declares the XML {declaration} '{name}'"
            fix = f"write its text out where {reference} is used and remove the declaration"
        elif declaration == "external DTD":
            what = f"names the external DTD '{name}'"
            fix = "remove the DOCTYPE"
        elif declaration == "attribute list":
            what = f"declares an XML attribute list for <{name}>"
            fix = "write the attributes on the elements and remove the declaration"
        elif declaration == "internal subset":
            what = "has an internal DTD subset ([...])"
            fix = "remove it"
        else:
            what = f"declares the XML {declaration} '{name}'"
            fix = "remove the declaration"
        super().__init__(
            path,
            f"line {line}: its <!DOCTYPE> {what}; a URDF with DTD declarations is refused "
            "(Pinocchio's URDF reader ignores them, an XML reader applies them: the two would "
            f"read different names and values); {fix}",
        )


class UnknownFrameError(RLEDControlError, _MessageKeyError):
    """A frame name (tip) is not in the model; lists the valid frames."""

    def __init__(self, name: str, available: Sequence[str], what: str = "frame") -> None:
        self.name = name
        self.available = tuple(available)
        super().__init__(
            f"{what} '{name}' does not exist in the model. "
            f"Available frame names: {_listing(self.available)}"
        )


class UnknownJointError(RLEDControlError, _MessageKeyError):
    """A joint name is not in the model; lists the valid joints."""

    def __init__(self, name: str, available: Sequence[str], what: str = "joint") -> None:
        self.name = name
        self.available = tuple(available)
        super().__init__(
            f"{what} '{name}' does not exist in the model. "
            f"Available joint names: {_listing(self.available)}"
        )


class InvalidTaskAxesError(RLEDControlError, ValueError):
    """Task axes are not a non-empty, duplicate-free subset of 'xyz', or exceed the DOF."""

    def __init__(self, task_axes: str, reason: str) -> None:
        self.task_axes = task_axes
        self.reason = reason
        super().__init__(f"invalid task axes '{task_axes}': {reason}")


class UnsupportedChainError(RLEDControlError, ValueError):
    """The URDF chain cannot be handled (mimic joint, closed chain, unreachable tip, ...)."""


class UnreachableTargetError(RLEDControlError, ValueError):
    """The task-space target lies outside the arm's reach."""


class StationaryTipError(RLEDControlError, ValueError):
    """The tip does not move along the task axes anywhere the arm can go: J(q) = 0.

    A tip on every joint's axis (a frame at a revolute joint's origin, or on its axis)
    cannot be driven by any controller, and the default gain rules divide by σ_max(J).

    Attributes:
        tip: the tip frame.
        task_axes: the task axes.
        configurations: how many configurations were examined.
        sigma_max: the largest σ_max(J) among them. [m/rad or m/m]
        where: which configurations, e.g. ``"a seeded workspace sample"``.
    """

    def __init__(
        self, tip: str, task_axes: str, configurations: int, sigma_max: float, where: str
    ) -> None:
        self.tip = tip
        self.task_axes = task_axes
        self.configurations = configurations
        self.sigma_max = sigma_max
        self.where = where
        super().__init__(
            f"the tip '{tip}' does not move along the task axes '{task_axes}' in any of the "
            f"{configurations} configurations of {where} (largest σ_max(J) = "
            f"{sigma_max:.3g}): it lies on the joints' axes, or moves only off the task "
            "axes; choose another tip (see `rled-control frames`) or other task axes"
        )


class StartCollisionWarning(RLEDControlWarning, UserWarning):
    """A run starts with two non-adjacent links in collision; it is simulated as asked.

    Issued by :func:`rled_control.design.from_arm.scenario_from_arm` when the start the user gave is
    in self-collision, or when no configuration of the default start's sample is collision-free (the
    URDF's collision geometry overlaps almost everywhere; pass such pairs as ``ignored_pairs`` to
    :class:`~rled_control.arm.collision.SelfCollisionChecker`, as MoveIt's SRDFs list them under
    ``disable_collisions``).

    Attributes:
        given: whether the start was the user's (``q0``) or the default rule's.
        q0: the start [rad or m].
        pairs: the colliding link pairs with the fraction of the sample each collides in
            (1.0 for a given start's own pairs).
        sample_size: configurations examined (1 for a given start).
    """

    def __init__(
        self,
        given: bool,
        q0: Sequence[float],
        pairs: Sequence[tuple[tuple[str, str], float]],
        sample_size: int,
    ) -> None:
        self.given = given
        self.q0 = tuple(float(v) for v in q0)
        self.pairs = tuple((tuple(pair), float(fraction)) for pair, fraction in pairs)
        self.sample_size = sample_size
        listed = ", ".join(
            f"{a}-{b}" + ("" if given else f" ({fraction:.0%})") for (a, b), fraction in self.pairs
        )
        if given:
            text = f"the given start q0 is in self-collision: {listed}"
        else:
            text = (
                f"no collision-free default start among {sample_size} configurations; the "
                f"pairs that collide most often in them: {listed}; starting in collision"
            )
        super().__init__(text)


class InertiaWarning(RLEDControlWarning, UserWarning):
    """A link's ``<inertial>`` tensor is not that of a rigid body; the URDF is used as written.

    Issued once per offending link when an arm is loaded (see :mod:`rled_control.arm.inertia`).

    Attributes:
        source: the URDF file.
        link: the link's name.
        mass: its ``<mass>`` [kg].
        inertia: ``(ixx, ixy, ixz, iyy, iyz, izz)`` as written [kg·m²].
        principal_moments: the tensor's eigenvalues, ascending [kg·m²].
        problems: what is wrong, one sentence each.
    """

    def __init__(
        self,
        source: str,
        link: str,
        mass: float,
        inertia: Sequence[float],
        principal_moments: Sequence[float],
        problems: Sequence[str],
    ) -> None:
        self.source = source
        self.link = link
        self.mass = mass
        self.inertia = tuple(inertia)
        self.principal_moments = tuple(principal_moments)
        self.problems = tuple(problems)
        written = ", ".join(
            f"{name}={value:.6g}"
            for name, value in zip(
                ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), self.inertia, strict=True
            )
        )
        super().__init__(
            f"URDF '{source}': link '{link}' (mass {mass:.6g} kg, inertia {written} kg·m²): "
            + "; ".join(self.problems)
            + ". The dynamics use it as written."
        )
