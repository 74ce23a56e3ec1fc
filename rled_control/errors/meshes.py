"""Errors of the mesh files a URDF names (the viewer's and the collision checker's geometry)."""

from __future__ import annotations

from collections.abc import Sequence

from rled_control.errors.base import (
    RLEDControlError,
    _listing,
)

__all__ = [
    "MeshFileError",
    "MeshNotFoundError",
]


class MeshNotFoundError(RLEDControlError, FileNotFoundError):
    """A visual or collision mesh referenced by the URDF could not be resolved."""

    def __init__(self, mesh_uri: str, searched: Sequence[str]) -> None:
        self.mesh_uri = mesh_uri
        self.searched = tuple(searched)
        super().__init__(
            f"mesh '{mesh_uri}' could not be resolved; package_dirs searched: "
            f"{_listing(self.searched)}. Pass package_dirs=[...] pointing at the folder that "
            "contains the package (dynamics and kinematics do not need meshes)."
        )


class MeshFileError(RLEDControlError, ValueError):
    """A URDF mesh file exists but is not a mesh (coal's assimp loader cannot read it).

    Attributes:
        link: the URDF link whose ``<visual>`` or ``<collision>`` names the mesh.
        kind: ``"visual"`` or ``"collision"``.
        mesh_uri: the ``filename`` as the URDF writes it.
        path: the file it resolves to.
        reason: the loader's message.
    """

    #: What a mesh file may be, for the message.
    VALID = (
        "a mesh file assimp reads, e.g. .stl, .dae (COLLADA), .obj, .ply; the viewer draws "
        ".stl, .dae and .obj"
    )

    def __init__(self, link: str, kind: str, mesh_uri: str, path: str, reason: str) -> None:
        self.link = link
        self.kind = kind
        self.mesh_uri = mesh_uri
        self.path = path
        self.reason = reason
        super().__init__(
            f"link '{link}': {kind} mesh '{mesh_uri}' ({path}) is not a mesh file the loader "
            f"can read ({reason}); expected {self.VALID}"
        )
