"""A URDF mesh that is not a mesh file: a clear error naming the link, the file, valid types.

The visual mesh feeds the viewer (an error: ``rled-control export`` exits 2); the collision
mesh feeds the self-collision report (the check is unavailable, with that error as reason).
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.arm.collision import SelfCollisionChecker
from rled_control.cli import main
from rled_control.errors import MeshFileError
from tests.browser import synthetic_result
from tests.mesh_files import one_link_urdf, write


def _arm(tmp_path: Path, visual: str | None, collision: str | None) -> ArmModel:
    urdf = write(
        tmp_path / "robot.urdf",
        one_link_urdf([visual] if visual else [], collision_mesh=collision),
    )
    return ArmModel.from_urdf(urdf, tip="tip", task_axes="x")


def test_a_visual_mesh_that_is_not_a_mesh_names_link_file_and_valid_types(tmp_path: Path) -> None:
    """``visual_model()`` raises MeshFileError (a ValueError) with the link, path and types."""
    arm = _arm(tmp_path, "/etc/passwd", None)
    with pytest.raises(MeshFileError) as caught:
        arm.visual_model()
    error = caught.value
    assert (error.link, error.kind, error.mesh_uri) == ("link1", "visual", "/etc/passwd")
    assert isinstance(error, ValueError)
    assert "link1" in str(error) and "/etc/passwd" in str(error) and ".stl" in str(error)


def test_a_collision_mesh_that_is_not_a_mesh_makes_the_report_unavailable(
    tmp_path: Path,
) -> None:
    """The self-collision check says why it is unavailable instead of raising coal's error."""
    write(tmp_path / "notes.stl", "these are my notes, not an STL\n")
    arm = _arm(tmp_path, None, "notes.stl")
    with pytest.raises(MeshFileError, match="link 'link1': collision mesh 'notes.stl'") as caught:
        arm.collision_model()
    assert "STL" in caught.value.reason and "Hint" not in caught.value.reason
    checker = SelfCollisionChecker(arm)
    assert not checker.available
    assert "notes.stl" in str(checker.reason) and "link1" in str(checker.reason)


def test_export_of_an_arm_with_such_a_mesh_exits_2_without_traceback(tmp_path: Path) -> None:
    """``rled-control export`` prints the error (link, file, valid types) and exits 2."""
    arm = _arm(tmp_path, "/etc/passwd", None)
    result = synthetic_result(arm, np.array([0.1]), np.array([0.6]), horizon=1.0, samples=11)
    saved = result.save(tmp_path / "result.npz")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["export", str(saved), str(tmp_path / "page.html")])
    assert code == 2
    text = err.getvalue()
    assert "Traceback" not in text
    assert "link 'link1'" in text and "/etc/passwd" in text and ".dae" in text
    assert not (tmp_path / "page.html").exists()
