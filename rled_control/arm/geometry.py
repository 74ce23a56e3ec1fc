"""The arm's visual and collision geometry: mesh files found, loaded and reduced with the model.

A URDF names its meshes by ``package://PKG/REST``, ``file://`` or plain paths; they are
looked up here (:func:`resolve_mesh_uri`) before Pinocchio loads them, so that a missing file
is a :class:`~rled_control.errors.MeshNotFoundError` naming the folders searched and a file
that is not a mesh a :class:`~rled_control.errors.MeshFileError` naming its link. The
geometry hangs on the full model and is reduced with it (locked joints folded), as
:class:`~rled_control.arm.model.ArmModel` reduces its dynamics.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rled_control.arm.urdf import UrdfDescription
from rled_control.errors import MeshFileError, MeshNotFoundError


def resolve_mesh_uri(uri: str, urdf_dir: Path, package_dirs: Sequence[Path]) -> Path | None:
    """Return the file a URDF mesh URI names, or ``None`` where it cannot be found.

    ``package://PKG/REST`` is looked up as ``DIR/PKG/REST`` for each of ``package_dirs``;
    ``file://`` and plain paths are taken as given, relative ones against the URDF's folder.
    """
    if uri.startswith("package://"):
        relative = uri[len("package://") :]
        for directory in package_dirs:
            candidate = Path(directory) / relative
            if candidate.is_file():
                return candidate
        return None
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    if not path.is_absolute():
        path = urdf_dir / path
    return path if path.is_file() else None


def default_package_dirs(urdf_path: Path) -> tuple[Path, ...]:
    """Folders searched for ``package://`` meshes when the caller names none.

    The URDF's folder, its four nearest parents, then each entry of ``ROS_PACKAGE_PATH``.
    """
    directories = [urdf_path.parent, *list(urdf_path.parents)[:4]]
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            directories.append(Path(entry))
    unique: list[Path] = []
    for directory in directories:
        if directory not in unique:
            unique.append(directory)
    return tuple(unique)


def reduced_geometry(
    *,
    kind: Any,
    full_model: pin.Model,
    urdf_text: str,
    description: UrdfDescription,
    urdf_path: Path,
    package_dirs: Sequence[Path],
    lock_ids: Sequence[int],
    q_reference: np.ndarray,
) -> Any:
    """The URDF's geometry of one kind, reduced as the model is (locked joints folded).

    Args:
        kind: ``pin.GeometryType.VISUAL`` or ``pin.GeometryType.COLLISION``.
        full_model: the Pinocchio model of the whole URDF, before locking.
        urdf_text: the URDF's text (Pinocchio reads geometry only from text or a file).
        description: the URDF's structure, for its mesh references.
        urdf_path: the URDF file, whose folder anchors relative mesh paths.
        package_dirs: folders holding the packages ``package://`` URIs name.
        lock_ids: joints of ``full_model`` to lock.
        q_reference: the full configuration the locked joints keep.

    Raises:
        MeshNotFoundError: a mesh URI cannot be resolved (names the folders searched).
        MeshFileError: a mesh file is not a mesh (names the link and the valid types).
    """
    tag = "collision" if kind == pin.GeometryType.COLLISION else "visual"
    urdf_dir = urdf_path.parent
    for mesh in description.meshes:
        if mesh.kind != tag or resolve_mesh_uri(mesh.filename, urdf_dir, package_dirs) is not None:
            continue
        searched = [str(d) for d in package_dirs]
        if not mesh.filename.startswith("package://"):
            searched = [str(urdf_dir)]
        raise MeshNotFoundError(mesh.filename, searched)
    try:
        geometry = pin.buildGeomFromUrdfString(
            full_model, urdf_text, kind, package_dirs=[str(d) for d in package_dirs]
        )
    except ValueError:  # coal's loader: a file it cannot read as a mesh
        unreadable = _unreadable_mesh(tag, description, urdf_dir, package_dirs)
        if unreadable is None:
            raise
        raise unreadable from None
    if lock_ids:
        _, (geometry,) = pin.buildReducedModel(full_model, [geometry], list(lock_ids), q_reference)
    return geometry


def _unreadable_mesh(
    tag: str, description: UrdfDescription, urdf_dir: Path, package_dirs: Sequence[Path]
) -> MeshFileError | None:
    """The first ``tag`` mesh (visual or collision) coal cannot load, as an error naming it."""
    import coal

    for mesh in description.meshes:
        if mesh.kind != tag:
            continue
        path = resolve_mesh_uri(mesh.filename, urdf_dir, package_dirs)
        if path is None:
            continue
        try:
            coal.MeshLoader().load(str(path))
        except ValueError as error:
            message = _loader_message(str(error))
            return MeshFileError(mesh.link, tag, mesh.filename, str(path), message)
    return None


def _loader_message(text: str) -> str:
    """The substance of coal's loader error (it opens with the C++ source location)."""
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    starts = [k for k, line in enumerate(lines) if line.startswith("message:")]
    body = lines[starts[0] + 1 :] if starts else lines
    kept = [line for line in body if not line.startswith("Hint:")]
    return " ".join(kept or lines[-1:]).rstrip(".")
