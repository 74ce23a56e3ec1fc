r"""The arm: a fixed-base serial chain from any URDF, with its rigid-body dynamics from Pinocchio.

:class:`ArmModel` loads a URDF, keeps the chain from the base (the URDF's root link) to a chosen
tip frame, locks every other joint, and exposes the quantities of the paper's plant (4) and
task map (1)-(2) in the toolkit's joint coordinates, one angle or displacement per DOF:

.. math::

    M(q)\ddot q + C(q, \dot q)\dot q + g(q) = \tau, \qquad X = h(q), \qquad
    \dot X = J(q)\dot q.

Pinocchio represents a continuous joint by (cos q, sin q); the conversion happens here and
nowhere else. An ``ArmModel`` is an immutable description; it keeps one private Pinocchio
``Data`` as a work buffer, so one instance must not be used from several threads at once.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from rled_control.arm.derived import DerivedCache, content_key, mesh_stamps
from rled_control.arm.frames import FrameInfo, describe_frames, find_frame_id
from rled_control.arm.geometry import default_package_dirs, reduced_geometry, resolve_mesh_uri
from rled_control.arm.inertia import InertiaProblem, warn_about_inertias
from rled_control.arm.reduction import reduce_to_chain
from rled_control.arm.robots import UnknownRobotError, example_robot_data_urdf
from rled_control.arm.urdf import UrdfDescription, parse_urdf, read_urdf_file
from rled_control.errors import (
    InvalidParameterError,
    InvalidTaskAxesError,
    RLEDControlError,
    UnknownFrameError,
    UnsupportedChainError,
    UrdfParseError,
)

__all__ = [
    "AXIS_INDEX",
    "ArmModel",
    "FrameInfo",
    "MissingInertiaError",
    "UnknownRobotError",
    "describe_frames",
    "example_robot_data_urdf",
    "find_frame_id",
    "resolve_mesh_uri",
]

#: The reduced collision geometry of each arm content (and mesh files) loaded in this process
#: (:mod:`rled_control.arm.derived`): :meth:`ArmModel.collision_model` copies it.
COLLISION_GEOMETRY: DerivedCache[Any] = DerivedCache()

Array = np.ndarray

#: Task axis letter -> row of the translational Jacobian.
AXIS_INDEX: Mapping[str, int] = MappingProxyType({"x": 0, "y": 1, "z": 2})


class MissingInertiaError(RLEDControlError, ValueError):
    """Moving links without mass: M(q) would be singular, so the arm cannot be simulated.

    Attributes:
        joints: the moving joints whose bodies have no mass.
        links: their child links.
    """

    def __init__(self, joints: Sequence[str], links: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self.links = tuple(links)
        super().__init__(
            f"the URDF gives no mass to the links moved by joints {list(self.joints)} "
            f"(links {list(self.links)}): the dynamics need an <inertial> with a positive "
            "mass on every moving link"
        )


def _parse_task_axes(task_axes: str) -> tuple[int, ...]:
    if not isinstance(task_axes, str) or not task_axes:
        raise InvalidTaskAxesError(
            str(task_axes), "give a non-empty string of distinct letters from 'xyz', e.g. 'xy'"
        )
    unknown = [axis for axis in task_axes if axis not in AXIS_INDEX]
    if unknown:
        raise InvalidTaskAxesError(
            task_axes, f"unknown axis {unknown[0]!r}; valid axes are 'x', 'y' and 'z'"
        )
    if len(set(task_axes)) != len(task_axes):
        raise InvalidTaskAxesError(task_axes, "an axis is repeated; give each axis at most once")
    return tuple(AXIS_INDEX[axis] for axis in task_axes)


class ArmModel:
    """A fixed-base serial chain from a URDF, base → tip, with Pinocchio dynamics.

    Build it with :meth:`from_urdf` or :meth:`from_example_robot_data`. Joints off the chain to
    the tip, and those named in ``locked_joints``, are locked; the joint vector ``q`` has one
    entry per remaining DOF, in chain order (:attr:`joint_names`).

    Attributes:
        n: number of moving joints (DOF of the chain).
        m: number of task axes.
        joint_names: URDF names of the moving joints, base to tip.
        joint_types: URDF types of the moving joints (revolute, continuous, prismatic).
        tip: the tip frame's name (a URDF link or joint).
        task_axes: the task axes, e.g. ``"xy"``.
        task_axis_indices: rows of the world position kept as task coordinates (x=0, y=1, z=2).
        gravity: gravity in the base frame [m/s²], shape (3,).
        urdf_path: the URDF file.
        urdf_text: the URDF file's exact content.
        package_dirs: folders searched for ``package://`` meshes.
        locked_joints: every locked 1-DOF URDF joint and its value [rad or m].
        lower_limits: lower joint limits [rad or m], ``-inf`` where none.
        upper_limits: upper joint limits [rad or m], ``+inf`` where none.
        velocity_limits: the URDF's ``<limit velocity>`` [rad/s or m/s], ``+inf`` where none
            (continuous joints may have one).
        effort_limits: the URDF's ``<limit effort>`` [N·m or N], ``+inf`` where none.
        pinocchio_model: the reduced fixed-base Pinocchio model of the chain.
        tip_frame_id: the tip's frame index in :attr:`pinocchio_model`.
        urdf: the URDF's structure (joints, links, meshes) as parsed here.
        inertia_problems: links whose ``<inertial>`` tensor is not a rigid body's (not positive
            definite, or against the triangle inequality; :mod:`rled_control.arm.inertia`): each
            was warned about (:class:`~rled_control.errors.InertiaWarning`) on loading and is
            used as written.
    """

    def __init__(
        self,
        *,
        urdf_path: Path,
        urdf_text: str,
        tip: str,
        task_axes: str,
        gravity: Sequence[float],
        package_dirs: Sequence[Path],
        locked_joints: Mapping[str, float] | None,
    ) -> None:
        """Build the arm; prefer :meth:`from_urdf`, which validates the path first.

        The text is parsed once for its structure (:func:`~rled_control.arm.urdf.parse_urdf`,
        kept as :attr:`urdf` for every other reader) and once by Pinocchio, in that order: the
        structure reader refuses what the two would read apart (a DOCTYPE with declarations)
        before Pinocchio sees the text.
        """
        source = str(urdf_path)
        self.urdf: UrdfDescription = parse_urdf(urdf_text, source)
        self.inertia_problems: tuple[InertiaProblem, ...] = warn_about_inertias(self.urdf, source)
        self.urdf_path = urdf_path
        self.urdf_text = urdf_text
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.task_axes = task_axes
        self.task_axis_indices = _parse_task_axes(task_axes)
        gravity_vector = np.asarray(gravity, dtype=float)
        if gravity_vector.shape != (3,) or not np.all(np.isfinite(gravity_vector)):
            raise InvalidParameterError("gravity", gravity, "give three finite numbers [m/s²]")
        self.gravity = gravity_vector
        self.gravity.setflags(write=False)

        try:
            full_model = pin.buildModelFromXML(urdf_text)
        except (RuntimeError, ValueError) as error:
            raise UrdfParseError(source, f"Pinocchio: {error}") from error
        self._full_model = full_model

        frame_names = [frame.name for frame in full_model.frames if frame.name != "universe"]
        self._frame_names = tuple(dict.fromkeys(frame_names))
        if tip not in self._frame_names:
            raise UnknownFrameError(tip, self._frame_names, what="tip frame")
        self.tip = tip

        reduction = reduce_to_chain(full_model, tip, locked_joints)
        locked = reduction.locked_joints
        self.locked_joints: Mapping[str, float] = locked
        self._lock_ids = reduction.lock_ids
        self._q_reference = reduction.q_reference

        model = reduction.model
        model.gravity = pin.Motion(self.gravity, np.zeros(3))
        self.pinocchio_model = model
        self._data = model.createData()
        self.tip_frame_id = find_frame_id(model, tip)

        names = tuple(model.names[1:])
        self.joint_names = names
        self.n = len(names)
        self.m = len(self.task_axis_indices)
        if self.n == 0:
            raise UnsupportedChainError(
                f"the chain from the base to '{tip}' has no moving joint "
                f"(locked: {sorted(locked)}); choose a tip further along a moving chain"
            )
        if self.m > self.n:
            raise InvalidTaskAxesError(
                task_axes,
                f"{self.m} task axes but the chain to '{tip}' has only {self.n} moving "
                f"joint(s) {list(names)}; use at most {self.n} axes",
            )
        types = []
        for name in names:
            urdf_joint = self.urdf.joints.get(name)
            types.append(urdf_joint.type if urdf_joint is not None else "revolute")
        self.joint_types = tuple(types)
        self.lower_limits = self._joint_values(names, "lower", -np.inf)
        self.upper_limits = self._joint_values(names, "upper", np.inf)
        self.velocity_limits = self._joint_values(names, "velocity", np.inf)
        self.effort_limits = self._joint_values(names, "effort", np.inf)

        self._continuous = tuple(
            (model.joints[j].idx_q, model.joints[j].idx_v)
            for j in range(1, model.njoints)
            if model.joints[j].nq == 2
        )
        self._simple_indices = np.array(
            [model.joints[j].idx_v for j in range(1, model.njoints) if model.joints[j].nq == 1],
            dtype=int,
        )
        self._simple_q_indices = np.array(
            [model.joints[j].idx_q for j in range(1, model.njoints) if model.joints[j].nq == 1],
            dtype=int,
        )
        self._axes = np.array(self.task_axis_indices, dtype=int)
        self._visual_model: Any = None
        self._collision_model: Any = None

    # ------------------------------------------------------------------ construction
    def _joint_values(self, names: Sequence[str], field: str, absent: float) -> Array:
        """A read-only (n,) array of one :class:`~rled_control.arm.urdf.UrdfJoint` field."""
        values = np.array(
            [
                getattr(self.urdf.joints[n], field) if n in self.urdf.joints else absent
                for n in names
            ],
            dtype=float,
        )
        values.setflags(write=False)
        return values

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        tip: str,
        task_axes: str = "xyz",
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        locked_joints: Mapping[str, float] | None = None,
    ) -> ArmModel:
        """Load the chain base → ``tip`` of a URDF file.

        Args:
            path: the URDF file.
            tip: a URDF link or joint name (see :meth:`frames`).
            task_axes: world axes kept as task coordinates, e.g. ``"xy"``.
            gravity: gravity in the base frame [m/s²].
            package_dirs: folders holding the packages that ``package://`` mesh URIs name;
                by default the URDF's folder, its parents and ``ROS_PACKAGE_PATH``. Only
                :meth:`visual_model` and :meth:`collision_model` need meshes.
            locked_joints: joint name → value [rad or m] for joints to lock; joints off the
                chain not named here are locked at 0.

        Raises:
            UrdfNotFoundError: the file does not exist (or is a folder).
            UrdfParseError: the URDF is malformed (with the parser's message) or not text.
            UnknownFrameError: ``tip`` is not a frame (with the list of frames).
            InvalidTaskAxesError: an unknown or repeated axis, or more axes than DOF.
            UnknownJointError: a locked joint is not in the model.
        """
        urdf_path, text = read_urdf_file(path)
        dirs = (
            tuple(Path(p).expanduser().resolve() for p in package_dirs)
            if package_dirs is not None
            else default_package_dirs(urdf_path)
        )
        return cls(
            urdf_path=urdf_path,
            urdf_text=text,
            tip=tip,
            task_axes=task_axes,
            gravity=gravity,
            package_dirs=dirs,
            locked_joints=locked_joints,
        )

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        tip: str,
        task_axes: str = "xyz",
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        locked_joints: Mapping[str, float] | None = None,
    ) -> ArmModel:
        """Load a robot of the ``example-robot-data`` package by its loader name.

        The base is always fixed, even for robots whose loader adds a free flyer.

        Raises:
            UnknownRobotError: no URDF loader of that name (with the list of names).
        """
        urdf_path, package_dir = example_robot_data_urdf(name)
        return cls.from_urdf(
            urdf_path,
            tip=tip,
            task_axes=task_axes,
            gravity=gravity,
            package_dirs=[package_dir],
            locked_joints=locked_joints,
        )

    # ------------------------------------------------------------------ description
    def frames(self) -> tuple[str, ...]:
        """Names that are valid as ``tip``: every URDF link and joint frame."""
        return self._frame_names

    def leaf_links(self) -> tuple[str, ...]:
        """URDF links that are no joint's parent (the ends of the kinematic tree)."""
        parents = {joint.parent for joint in self.urdf.joints.values()}
        return tuple(link for link in self.urdf.links if link not in parents)

    def massless_joints(self) -> tuple[str, ...]:
        """Moving joints whose body (child link and the links fixed to it) has zero mass.

        The joint-space inertia M(q) needs mass beyond every moving joint; a URDF without
        ``<inertial>`` on its moving links gives a singular M, so simulations refuse it.
        """
        model = self.pinocchio_model
        return tuple(
            model.names[j] for j in range(1, model.njoints) if not model.inertias[j].mass > 0.0
        )

    def check_inertias(self) -> None:
        """Raise :class:`MissingInertiaError` if a moving joint's body has no mass."""
        massless = self.massless_joints()
        if massless:
            links = [self.urdf.joints[name].child for name in massless if name in self.urdf.joints]
            raise MissingInertiaError(massless, links)

    def links_without_inertia(self) -> tuple[str, ...]:
        """Links moved by the chain's joints that carry no ``<inertial>``."""
        children = {
            self.urdf.joints[name].child for name in self.joint_names if name in self.urdf.joints
        }
        return tuple(sorted(link for link in children if link not in self.urdf.links_with_inertia))

    def __repr__(self) -> str:
        return (
            f"ArmModel('{self.urdf.robot_name}', tip='{self.tip}', task_axes='{self.task_axes}', "
            f"n={self.n}, joints={list(self.joint_names)})"
        )

    # ------------------------------------------------------------------ conversions
    def to_pinocchio(self, q: Array) -> Array:
        """Pinocchio configuration (nq,) of the joint vector ``q`` (n,): cos/sin for continuous."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"q must have shape ({self.n},), got {q.shape}")
        if not self._continuous:
            return q
        q_pin = np.empty(self.pinocchio_model.nq)
        q_pin[self._simple_q_indices] = q[self._simple_indices]
        for idx_q, idx_v in self._continuous:
            q_pin[idx_q] = math.cos(q[idx_v])
            q_pin[idx_q + 1] = math.sin(q[idx_v])
        return q_pin

    def from_pinocchio(self, q_pin: Array) -> Array:
        """Joint vector (n,) of a Pinocchio configuration (nq,)."""
        q_pin = np.asarray(q_pin, dtype=float)
        if not self._continuous:
            return q_pin.copy()
        q = np.empty(self.n)
        q[self._simple_indices] = q_pin[self._simple_q_indices]
        for idx_q, idx_v in self._continuous:
            q[idx_v] = math.atan2(q_pin[idx_q + 1], q_pin[idx_q])
        return q

    # ------------------------------------------------------------------ kinematics
    def full_position(self, q: Array) -> Array:
        """Tip position in the base frame, all three axes [m], shape (3,)."""
        pin.framesForwardKinematics(self.pinocchio_model, self._data, self.to_pinocchio(q))
        return np.array(self._data.oMf[self.tip_frame_id].translation)

    def position(self, q: Array) -> Array:
        """Task position X = h(q) [m], shape (m,): the tip position on the task axes."""
        return self.full_position(q)[self._axes]

    def jacobian(self, q: Array) -> Array:
        """Task Jacobian J(q) (m, n): translational rows, base-aligned, on the task axes."""
        jacobian_6d = pin.computeFrameJacobian(
            self.pinocchio_model,
            self._data,
            self.to_pinocchio(q),
            self.tip_frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        # a one-joint chain's 6 x 1 Jacobian comes back from eigenpy as a (6,) vector
        return np.array(np.reshape(jacobian_6d, (6, self.n))[self._axes, :])

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: Array) -> Array:
        """Joint-space inertia M(q) (n, n), symmetric positive definite (Property 2)."""
        upper = pin.crba(self.pinocchio_model, self._data, self.to_pinocchio(q))
        upper = np.triu(upper)
        return upper + np.triu(upper, 1).T

    def coriolis_matrix(self, q: Array, qd: Array) -> Array:
        """Coriolis and centrifugal matrix C(q, q̇) (n, n) with Ṁ − 2C skew (Property 3)."""
        return np.array(
            pin.computeCoriolisMatrix(
                self.pinocchio_model, self._data, self.to_pinocchio(q), np.asarray(qd, float)
            )
        )

    def gravity_torque(self, q: Array) -> Array:
        """Gravity torque g(q) = ∂P/∂q [N·m or N], shape (n,)."""
        return np.array(
            pin.computeGeneralizedGravity(self.pinocchio_model, self._data, self.to_pinocchio(q))
        )

    def acceleration(self, q: Array, qd: Array, tau: Array) -> Array:
        """Forward dynamics q̈ = M⁻¹(τ − C q̇ − g) (articulated-body algorithm), shape (n,)."""
        return np.array(
            pin.aba(
                self.pinocchio_model,
                self._data,
                self.to_pinocchio(q),
                np.asarray(qd, dtype=float),
                np.asarray(tau, dtype=float),
            )
        )

    def kinetic_energy(self, q: Array, qd: Array) -> float:
        """Kinetic energy ½ q̇ᵀ M(q) q̇ [J]."""
        return float(
            pin.computeKineticEnergy(
                self.pinocchio_model, self._data, self.to_pinocchio(q), np.asarray(qd, float)
            )
        )

    def potential_energy(self, q: Array) -> float:
        """Gravitational potential energy P(q) [J], with g(q) = ∂P/∂q."""
        return float(
            pin.computePotentialEnergy(self.pinocchio_model, self._data, self.to_pinocchio(q))
        )

    # ------------------------------------------------------------------ geometry
    def visual_model(self) -> Any:
        """Pinocchio ``GeometryModel`` of the visual geometry, attached to the reduced model.

        Built on the first call and kept.

        Raises:
            MeshNotFoundError: a mesh URI cannot be resolved (names the folders searched).
            MeshFileError: a mesh file is not a mesh (names the link and the valid types).
        """
        if self._visual_model is None:
            self._visual_model = self._reduced_geometry(pin.GeometryType.VISUAL)
        return self._visual_model

    def collision_model(self) -> Any:
        """Pinocchio ``GeometryModel`` of the ``<collision>`` geometry, on the reduced model.

        Built on the first call (loading collision meshes can take a while) and kept; it has
        no collision pairs: :class:`rled_control.arm.collision.SelfCollisionChecker` chooses them
        on a copy. Empty when the URDF has no ``<collision>`` element.

        Raises:
            MeshNotFoundError: a collision mesh URI cannot be resolved.
            MeshFileError: a collision mesh file is not a mesh.
        """
        if self._collision_model is None:
            # an arm of the same content (and the same mesh files) shares one loading per
            # process (rled_control.arm.derived); each arm keeps its own copy
            key = (content_key(self), mesh_stamps(self, "collision"))
            shared = COLLISION_GEOMETRY.get(
                key, lambda: self._reduced_geometry(pin.GeometryType.COLLISION)
            )
            self._collision_model = shared.copy()
        return self._collision_model

    def _reduced_geometry(self, kind: Any) -> Any:
        """The URDF's geometry of one kind, reduced as the model is (locked joints folded)."""
        return reduced_geometry(
            kind=kind,
            full_model=self._full_model,
            urdf_text=self.urdf_text,
            description=self.urdf,
            urdf_path=self.urdf_path,
            package_dirs=self.package_dirs,
            lock_ids=self._lock_ids,
            q_reference=self._q_reference,
        )
