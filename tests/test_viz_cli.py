"""``rled-control export``: a saved result to one HTML file; bad options are reported."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from rled_control.cli import main
from tests.arms import load_arm
from tests.browser import synthetic_result


@pytest.fixture(scope="module")
def result_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    arm = load_arm("paper")
    result = synthetic_result(arm, np.array([0.2, 1.4]), np.array([0.9, 0.6]), horizon=2.0)
    return result.save(tmp_path_factory.mktemp("cli") / "result.npz")


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _animation_duration(page: str) -> float:
    """The duration of the animation embedded in an exported page [s]."""
    match = re.search(r"var commands = (\[.*?\]);", page, flags=re.S)
    assert match is not None
    encoded = json.loads(match[1])
    command = umsgpack.unpackb(base64.b64decode(encoded[-1]))
    assert command["type"] == "set_animation"
    return max(
        track["keys"][-1]["time"] / animation["clip"]["fps"]
        for animation in command["animations"]
        for track in animation["clip"]["tracks"]
    )


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_export_writes_the_page_at_the_speed_asked(
    result_file: Path, tmp_path: Path, speed: float
) -> None:
    """Exit 0, the file is written, and its animation lasts horizon / speed."""
    target = tmp_path / f"x{speed:g}.html"
    code, stdout, stderr = run_cli(
        "export", str(result_file), str(target), "--speed", str(speed), "--fps", "12"
    )
    assert code == 0, stderr
    assert str(target) in stdout
    assert _animation_duration(target.read_text()) == pytest.approx(2.0 / speed, rel=1e-12)


def test_export_rejects_a_bad_speed(result_file: Path, tmp_path: Path) -> None:
    """A non-positive speed is reported as a CLI error (exit 2), and no file is written."""
    target = tmp_path / "bad.html"
    code, _, stderr = run_cli("export", str(result_file), str(target), "--speed", "0")
    assert code == 2
    assert "speed" in stderr and "> 0" in stderr
    assert not target.exists()
