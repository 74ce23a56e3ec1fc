"""An HTML playback embeds a mesh's texture only if it is an image under the robot's folders.

Each case writes real files: a URDF in ``robot/``, COLLADA meshes in ``robot/meshes/``, an
allowed PNG texture in ``robot/textures/``, and secrets outside ``robot/`` (a PNG image and a
text file) or refused for their content. The page is the real export (:func:`to_html`); its
embedded commands are decoded (base64, then msgpack) and searched for the secret's bytes and
their base64, as is the page's own text.
"""

from __future__ import annotations

import base64
import json
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import umsgpack

from rled_control import ArmModel
from rled_control.viz import to_html
from rled_control.viz.mesh_resources import (
    BLANK_IMAGE_URI,
    MeshResourceWarning,
    image_mime_type,
)
from tests.browser import browser, color_pixels, open_viewer, synthetic_result  # noqa: F401
from tests.mesh_files import one_link_urdf, png_bytes, textured_dae, write

ALLOWED_PNG = png_bytes(rgb=(10, 200, 30))
SECRET_PNG = png_bytes(rgb=(123, 45, 67)) + b"secret-image-tail-7f3a9c"
SECRET_TEXT = b"SECRET-KEY=hunter2-4b1d0c9e\n" * 4


def _encoded_commands(page: str) -> list[bytes]:
    """The msgpack bytes of every command the page embeds."""
    match = re.search(r"var commands = (\[.*?\]);", page, flags=re.S)
    assert match is not None
    return [base64.b64decode(item) for item in json.loads(match[1])]


def _decoded_commands(page: str) -> list[dict[str, object]]:
    return [umsgpack.unpackb(data) for data in _encoded_commands(page)]


def _payload(page: str) -> bytes:
    """Everything the page carries: its text and its decoded commands, as bytes."""
    return page.encode("utf-8") + b"".join(_encoded_commands(page))


def _resources(page: str) -> dict[str, str]:
    """Image reference → data URI of every DAE object in the page."""
    resources: dict[str, str] = {}
    for command in _decoded_commands(page):
        inner = command.get("object")
        if isinstance(inner, dict) and isinstance(inner.get("object"), dict):
            resources.update(inner["object"].get("resources", {}))
    return resources


def _export(tmp_path: Path, meshes: list[str]) -> tuple[str, list[MeshResourceWarning]]:
    urdf = write(tmp_path / "robot" / "robot.urdf", one_link_urdf(meshes))
    arm = ArmModel.from_urdf(urdf, tip="tip", task_axes="x")
    result = synthetic_result(arm, np.array([0.1]), np.array([0.6]), horizon=1.0, samples=11)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        page = to_html(result, tmp_path / "page.html", fps=5.0, arm=arm).read_text()
    return page, [w.message for w in seen if isinstance(w.message, MeshResourceWarning)]


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    """The robot's folder with the allowed texture and its mesh; secrets beside it."""
    write(tmp_path / "robot" / "textures" / "allowed.png", ALLOWED_PNG)
    write(tmp_path / "robot" / "meshes" / "good.dae", textured_dae("../textures/allowed.png"))
    write(tmp_path / "secret.png", SECRET_PNG)
    write(tmp_path / "secret.txt", SECRET_TEXT)
    return tmp_path


def _refusal_cases(root: Path) -> dict[str, tuple[str, bytes]]:
    """Case → (the ``<init_from>`` reference, the secret bytes it must not leak)."""
    (root / "robot" / "textures" / "link.png").symlink_to(root / "secret.png")
    write(root / "robot" / "textures" / "notes.png", SECRET_TEXT)  # right name, not an image
    return {
        "etc_passwd": ("/etc/passwd", Path("/etc/passwd").read_bytes()),
        "dotdot_outside": ("../../secret.png", SECRET_PNG),
        "absolute_outside": (str(root / "secret.png"), SECRET_PNG),
        "file_uri_outside": ((root / "secret.png").as_uri(), SECRET_PNG),
        "symlink_escaping": ("../textures/link.png", SECRET_PNG),
        "text_outside": ("../../secret.txt", SECRET_TEXT),
        "text_named_png_inside": ("../textures/notes.png", SECRET_TEXT),
    }


CASES = [
    "etc_passwd",
    "dotdot_outside",
    "absolute_outside",
    "file_uri_outside",
    "symlink_escaping",
    "text_outside",
    "text_named_png_inside",
]


@pytest.mark.parametrize("case", CASES)
def test_only_the_allowed_image_is_embedded(robot: Path, case: str) -> None:
    """A refused reference leaks neither its bytes nor their base64; the allowed PNG is there.

    The refused one is replaced by the blank image and named in a warning with its mesh.
    """
    reference, secret = _refusal_cases(robot)[case]
    write(robot / "robot" / "meshes" / "evil.dae", textured_dae(reference))
    page, refused = _export(robot, ["meshes/good.dae", "meshes/evil.dae"])

    payload = _payload(page)
    assert secret not in payload
    assert base64.b64encode(secret) not in payload
    assert base64.b64encode(secret[:48]) not in payload  # any embedding starts with these
    resources = _resources(page)
    allowed_uri = "data:image/png;base64," + base64.b64encode(ALLOWED_PNG).decode()
    assert resources["../textures/allowed.png"] == allowed_uri
    assert resources[reference] == BLANK_IMAGE_URI
    assert [(w.mesh, w.reference) for w in refused] == [("link1_1", reference)]
    assert "evil.dae" in str(refused[0])


def test_an_obj_material_library_is_not_embedded(robot: Path) -> None:
    """An OBJ's ``mtllib`` and its ``map_Kd`` image are not read into the page.

    (Guard: meshcat embeds an OBJ's text alone; this fails if material libraries start being
    embedded without the filter.)
    """
    write(robot / "secret.mtl", b"newmtl m\nmap_Kd secret.png\n# " + SECRET_TEXT)
    obj = "mtllib ../../secret.mtl\nusemtl m\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n"
    write(robot / "robot" / "meshes" / "part.obj", obj)
    page, _ = _export(robot, ["meshes/good.dae", "meshes/part.obj"])
    payload = _payload(page)
    for secret in (SECRET_TEXT, SECRET_PNG):
        assert secret not in payload and base64.b64encode(secret[:48]) not in payload
    assert base64.b64encode(ALLOWED_PNG) in payload


def test_package_folder_of_a_package_mesh_may_hold_textures(tmp_path: Path) -> None:
    """A ``package://`` mesh takes its texture from its package, outside the URDF's folder."""
    package = tmp_path / "share" / "arm_description"
    write(package / "textures" / "allowed.png", ALLOWED_PNG)
    write(package / "meshes" / "good.dae", textured_dae("../textures/allowed.png"))
    urdf = write(
        tmp_path / "robot" / "robot.urdf",
        one_link_urdf(["package://arm_description/meshes/good.dae"]),
    )
    arm = ArmModel.from_urdf(urdf, tip="tip", task_axes="x", package_dirs=[tmp_path / "share"])
    result = synthetic_result(arm, np.array([0.1]), np.array([0.6]), horizon=1.0, samples=11)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshResourceWarning)
        page = to_html(result, tmp_path / "page.html", fps=5.0, arm=arm).read_text()
    assert base64.b64encode(ALLOWED_PNG) in _payload(page)


@pytest.mark.parametrize(
    ("data", "mime"),
    [
        (png_bytes(), "image/png"),
        (b"\xff\xd8\xff\xe0\x00\x10JFIF\x00", "image/jpeg"),
        (b"GIF89a\x01\x00\x01\x00", "image/gif"),
        (b"RIFF\x1a\x00\x00\x00WEBPVP8 ", "image/webp"),
        (
            b"BM" + (30).to_bytes(4, "little") + bytes(8) + (40).to_bytes(4, "little") + bytes(12),
            "image/bmp",
        ),
        (b"BMW owners' secret list, not a bitmap at all", None),
        (b"root:x:0:0:root:/root:/bin/bash\n", None),
        (b"", None),
    ],
)
def test_image_types_are_told_by_their_first_bytes(data: bytes, mime: str | None) -> None:
    """PNG, JPEG, GIF, WebP and (consistent) BMP headers are images; text is not."""
    assert image_mime_type(data) == mime


@pytest.mark.browser
def test_in_the_browser_the_page_requests_no_file_and_draws_the_texture(
    robot: Path,
    browser: Any,  # noqa: F811
) -> None:
    """In Chromium the page requests no file and the mesh shows the allowed texture.

    Refused references are blank images; references are matched verbatim (``./`` included).
    """
    write(robot / "robot" / "meshes" / "dotted.dae", textured_dae("./../textures/allowed.png"))
    write(robot / "robot" / "meshes" / "evil.dae", textured_dae("/etc/passwd", x0=0.15))
    _export(robot, ["meshes/dotted.dae", "meshes/evil.dae"])
    viewer = open_viewer(browser, (robot / "page.html").as_uri())
    viewer.seek(0.0)
    assert viewer.outside() == [] and viewer.errors == []
    textured = color_pixels(viewer.canvas(), 0x0AC81E, tolerance=60)
    viewer.set_visible(["meshcat", "robot"], False)
    assert textured > 50 and color_pixels(viewer.canvas(), 0x0AC81E, tolerance=60) < textured / 10
