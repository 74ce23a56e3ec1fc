"""``rled-control info``: the model summary agrees with the URDF it was loaded from."""

from __future__ import annotations

import contextlib
import io
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

from rled_control.cli import main

REPO = Path(__file__).resolve().parent.parent
PAPER_URDF = REPO / "robots" / "urdf" / "liu_poignet_2link.urdf"


def run_cli(*argv: str) -> tuple[int, str, str]:
    """Run ``rled-control ARGV`` in-process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def paper_info() -> str:
    """The info output of the paper's arm."""
    code, stdout, stderr = run_cli(
        "info", str(PAPER_URDF), "--tip", "tip", "--task-axes", "xy", "--gravity", "0", "-9.81", "0"
    )
    assert code == 0, stderr
    return stdout


def test_info_lists_the_chain_joints(paper_info: str) -> None:
    """n, m and each moving joint with its type, as in the URDF's <joint> elements."""
    root = ElementTree.parse(PAPER_URDF).getroot()
    moving = [j for j in root.iter("joint") if j.get("type") in ("revolute", "continuous")]
    assert f"n = {len(moving)}" in paper_info and "(m = 2)" in paper_info
    for joint in moving:
        assert any(
            joint.get("name") in line and joint.get("type") in line
            for line in paper_info.splitlines()
        )


def test_info_total_mass_is_the_sum_of_the_urdf_masses(paper_info: str) -> None:
    """The moving mass equals the sum of the <mass> of every link (all move with the chain)."""
    root = ElementTree.parse(PAPER_URDF).getroot()
    total = sum(float(mass.get("value", 0.0)) for mass in root.iter("mass"))
    assert f"moving mass  {total:.6g} kg" in paper_info


def test_info_kinematic_parameters_are_the_urdf_offsets(paper_info: str) -> None:
    """θ_J rows give the joint-origin offsets of joint2 (x) and tip_joint (x, y)."""
    root = ElementTree.parse(PAPER_URDF).getroot()
    origins = {
        j.get("name"): [float(v) for v in j.find("origin").get("xyz").split()]
        for j in root.iter("joint")
    }
    expected = {
        "joint2.x": origins["joint2"][0],
        "tip_joint.x": origins["tip_joint"][0],
        "tip_joint.y": origins["tip_joint"][1],
    }
    rows = {
        parts[0]: parts[1]
        for parts in (line.split() for line in paper_info.splitlines())
        if len(parts) == 2 and parts[0] in expected
    }
    for name, value in expected.items():
        assert float(rows[name]) == pytest.approx(value, rel=1e-5)


def test_info_unknown_tip_lists_the_frames() -> None:
    """An unknown tip exits 2 with the list of valid frames."""
    code, _, stderr = run_cli("info", str(PAPER_URDF), "--tip", "nope")
    assert code == 2
    assert "'nope' does not exist" in stderr and "'tip'" in stderr
