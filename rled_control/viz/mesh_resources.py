"""What a mesh may pull into a page: texture images from the robot's own folders, nothing else.

A COLLADA (``.dae``) mesh names its texture images in ``<library_images>`` (``<init_from>``:
a relative path, an absolute one, a ``file://`` URI, ...). Pinocchio's meshcat loader reads
every file named there and embeds it, base64, in the scene, whatever it is and wherever it
lies, so a mesh whose texture is ``/etc/passwd`` put that file into a shared HTML playback.
:class:`FilteredMeshcatVisualizer` loads DAE meshes with :class:`FilteredDaeMeshGeometry`
instead, which embeds a referenced file only when

- its real path (``..`` and symlinks resolved) lies under one of the :class:`TextureFolders`:
  the URDF's folder, and the package folder (``DIR/PKG``) that resolved each
  ``package://PKG/...`` visual mesh;
- it is a regular file whose first bytes are those of an image the viewer can display
  (:func:`image_mime_type`: PNG, JPEG, GIF, WebP, BMP), and it is embedded as that image type.

Any other reference (outside those folders, missing, not an image, or a URL such as
``http://``) is not read and not embedded: it is replaced by a blank white image (so the
viewer requests nothing either) and a :class:`MeshResourceWarning` names the mesh and the
refused reference. ``data:image/...`` URIs are left to the viewer: they are part of the mesh
file's own text, embedded as the mesh is.

The other mesh formats pull in no other file: meshcat embeds an OBJ's text alone (its
``mtllib`` material library and the ``map_Kd`` images it names are not read) and an STL's
bytes alone.
"""

from __future__ import annotations

import base64
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import unquote, urlsplit
from xml.etree import ElementTree

with warnings.catch_warnings():  # meshcat 0.3.2 imports a pyzmq module deprecated since 17
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import DaeMeshGeometry

from rled_control.errors import RLEDControlWarning

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = [
    "BLANK_IMAGE_URI",
    "FilteredDaeMeshGeometry",
    "FilteredMeshcatVisualizer",
    "MeshResourceWarning",
    "TextureFolders",
    "image_mime_type",
]

#: A 1×1 opaque white PNG: what a refused texture reference is replaced by (the material's
#: own colour then shows, and the viewer fetches nothing).
BLANK_IMAGE_URI = (
    "data:image/png;base64,"
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGP4//8/AAX+Av4N70a4AAAAAElFTkSuQmCC"
)

#: The image types embedded, as named in warnings.
IMAGE_TYPES = "PNG, JPEG, GIF, WebP or BMP"

_URL_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
_BMP_HEADER_SIZES = frozenset({12, 16, 40, 52, 56, 64, 108, 124})


class MeshResourceWarning(RLEDControlWarning, UserWarning):
    """A file a mesh references was not embedded in the scene (the mesh is drawn without it).

    Attributes:
        mesh: the geometry's name in the URDF's visual model (``<link>_<k>``).
        mesh_path: the mesh file.
        reference: the reference as the mesh writes it (an ``<init_from>`` text).
        reason: why it was refused.
    """

    def __init__(self, mesh: str, mesh_path: str, reference: str, reason: str) -> None:
        self.mesh = mesh
        self.mesh_path = mesh_path
        self.reference = reference
        self.reason = reason
        super().__init__(
            f"mesh '{mesh}' ({mesh_path}): texture reference {reference!r} not embedded: "
            f"{reason}; the mesh is drawn without it"
        )


def image_mime_type(data: bytes) -> str | None:
    """The MIME type of an image the viewer displays, by its first bytes; ``None`` otherwise.

    PNG (8-byte signature), JPEG (SOI marker then a marker), GIF (``GIF87a``/``GIF89a``),
    WebP (a RIFF ``WEBP`` container) and BMP (``BM``, a file size equal to the data's, and a
    known DIB header size, since two letters alone would admit text files).
    """
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "image/png"
    if data.startswith(b"\xff\xd8\xff"):
        return "image/jpeg"
    if data[:6] in (b"GIF87a", b"GIF89a"):
        return "image/gif"
    if len(data) >= 12 and data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if (
        len(data) >= 26
        and data[:2] == b"BM"
        and int.from_bytes(data[2:6], "little") == len(data)
        and int.from_bytes(data[14:18], "little") in _BMP_HEADER_SIZES
    ):
        return "image/bmp"
    return None


def _is_under(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


@dataclass(frozen=True)
class TextureFolders:
    """The folders whose images a mesh may embed (real paths, symlinks resolved).

    Attributes:
        folders: the URDF's folder, then each package folder that resolved a visual mesh.
    """

    folders: tuple[Path, ...]

    @classmethod
    def of_arm(cls, arm: ArmModel) -> TextureFolders:
        """The URDF's folder and the ``DIR/PKG`` folders its ``package://`` visual meshes use."""
        folders = [arm.urdf_path.parent.resolve()]
        for uri in arm.urdf.mesh_uris:
            if not uri.startswith("package://"):
                continue
            relative = uri[len("package://") :]
            package = relative.split("/", 1)[0]
            if package in ("", ".", ".."):
                continue
            for directory in arm.package_dirs:
                if (Path(directory) / relative).is_file():
                    root = (Path(directory) / package).resolve()
                    if _is_under(root, Path(directory).resolve()):
                        folders.append(root)
                    break
        unique: list[Path] = []
        for folder in folders:
            if folder not in unique:
                unique.append(folder)
        return cls(tuple(unique))

    def contains(self, path: Path) -> bool:
        """Whether the real path ``path`` lies under one of the folders."""
        return any(_is_under(path, folder) for folder in self.folders)

    def listing(self) -> str:
        """The folders, for messages."""
        return ", ".join(str(folder) for folder in self.folders)


def _image_references(dae_text: str) -> list[str]:
    """The ``<init_from>`` texts of the images of a COLLADA document, as the viewer reads them.

    The viewer (three.js ``ColladaLoader``) takes, for each ``<image>`` of each
    ``<library_images>``, the text content of its first ``<init_from>``, and asks for that URL
    verbatim. Namespaces are ignored, as the browser's ``getElementsByTagName`` does.
    """

    def local(tag: Any) -> str:
        return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""

    try:
        root = ElementTree.fromstring(dae_text)
    except ElementTree.ParseError:
        return []
    references: list[str] = []
    for library in root.iter():
        if local(library.tag) != "library_images":
            continue
        for image in library:
            if local(image.tag) != "image":
                continue
            for element in image.iter():
                if local(element.tag) == "init_from":
                    references.append("".join(element.itertext()))
                    break
    return references


def _file_of(reference: str, mesh_folder: Path) -> Path | str:
    """The file a reference names (not yet checked), or why it names none."""
    if _URL_SCHEME.match(reference) and not re.match(r"^[A-Za-z]:[\\/]", reference):
        parts = urlsplit(reference)
        if parts.scheme.lower() != "file":
            return f"a '{parts.scheme}:' URL, not a file of the robot"
        if parts.netloc not in ("", "localhost"):
            return f"a file:// URI on another host ({parts.netloc})"
        path = Path(unquote(parts.path))
    else:
        path = Path(reference)
        if not (mesh_folder / path).exists() and "%" in reference:
            path = Path(unquote(reference))
    return path if path.is_absolute() else mesh_folder / path


def embeddable_image(reference: str, mesh_folder: Path, folders: TextureFolders) -> str:
    """The data URI of the image ``reference`` names, if it may be embedded.

    Args:
        reference: the ``<init_from>`` text (stripped).
        mesh_folder: the folder of the mesh file (relative references start there).
        folders: where images may come from.

    Returns:
        ``data:<image type>;base64,...`` of the file.

    Raises:
        ValueError: the reference may not be embedded (the message says why).
    """
    target = _file_of(reference, mesh_folder)
    if isinstance(target, str):
        raise ValueError(target)
    real = target.resolve()
    if not folders.contains(real):
        raise ValueError(
            f"{real} lies outside the folders a mesh may take images from ({folders.listing()})"
        )
    if not real.is_file():
        raise ValueError(f"{real} is not a file" if real.exists() else f"{real} does not exist")
    data = real.read_bytes()
    mime = image_mime_type(data)
    if mime is None:
        raise ValueError(f"{real} is not an image ({IMAGE_TYPES}, by its first bytes)")
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


class FilteredDaeMeshGeometry(DaeMeshGeometry):
    """Pinocchio's COLLADA scene element, with texture images filtered (module docstring).

    The mesh's text is embedded as Pinocchio embeds it; ``img_resources`` maps each image
    reference, verbatim and stripped, to the embedded image or to :data:`BLANK_IMAGE_URI`.
    """

    def __init__(self, dae_path: str | Path, folders: TextureFolders, mesh_name: str) -> None:
        """Read the mesh ``dae_path`` and the images it may embed; warn about the others."""
        mg.ReferenceSceneElement.__init__(self)  # not DaeMeshGeometry's: it reads any file
        self.path = None
        self.material = None
        self.intrinsic_transform = mg.tf.identity_matrix()
        path = Path(dae_path)
        self.dae_raw = path.read_text(encoding="utf-8")
        self.img_resources: dict[str, str] = {}
        for raw in _image_references(self.dae_raw):
            reference = raw.strip()
            if not reference or reference.lower().startswith("data:image/"):
                continue
            try:
                uri = embeddable_image(reference, path.parent, folders)
            except (ValueError, OSError) as refusal:
                warnings.warn(
                    MeshResourceWarning(mesh_name, str(path), reference, str(refusal)),
                    stacklevel=2,
                )
                uri = BLANK_IMAGE_URI
            self.img_resources[raw] = uri
            self.img_resources[reference] = uri


class FilteredMeshcatVisualizer(MeshcatVisualizer):
    """Pinocchio's ``MeshcatVisualizer`` whose DAE meshes embed only allowed images."""

    def __init__(
        self,
        model: Any,
        collision_model: Any,
        visual_model: Any,
        *,
        texture_folders: TextureFolders,
    ) -> None:
        """As ``MeshcatVisualizer(model, collision_model, visual_model)``."""
        super().__init__(model, collision_model, visual_model)
        self.texture_folders = texture_folders

    def loadMeshFromFile(self, geometry_object: Any) -> Any:  # noqa: N802 (Pinocchio's name)
        """Load a mesh file as Pinocchio does, DAE ones through the image filter."""
        mesh_path = str(geometry_object.meshPath)
        if mesh_path and Path(mesh_path).suffix.lower() == ".dae":
            return FilteredDaeMeshGeometry(mesh_path, self.texture_folders, geometry_object.name)
        return super().loadMeshFromFile(geometry_object)
