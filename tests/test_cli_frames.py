"""``rled-control frames``: the frames a tip may be, leaf links marked."""

from __future__ import annotations

import pytest

from rled_control.arm.model import describe_frames
from rled_control.cli import main

from .arms import PAPER_URDF, load_arm


def test_describe_frames_agrees_with_arm_models() -> None:
    """A frame's moving chain is the joint list ArmModel builds for that tip; leaves marked."""
    for case, tip in (("paper", "tip"), ("ur5", "tool0"), ("baxter", "right_gripper")):
        arm = load_arm(case)
        by_name = {info.name: info for info in describe_frames(arm.urdf_path)}
        assert by_name[tip].chain == arm.joint_names
        assert by_name[tip].leaf
    assert not {info.name: info for info in describe_frames(PAPER_URDF)}["link2"].leaf


def test_frames_command_marks_leaves(capsys: pytest.CaptureFixture[str]) -> None:
    """The command prints every frame once and marks exactly the leaf links with '*'."""
    assert main(["frames", str(PAPER_URDF)]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line for line in lines[1:] if line and not line.startswith(" ")}
    frames = {info.name: info for info in describe_frames(PAPER_URDF)}
    assert set(frames) <= set(rows)
    for name, info in frames.items():
        assert ("*" in rows[name].split()[3:4]) == info.leaf


def test_frames_command_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    """A missing URDF is an error naming the path, exit status 2."""
    assert main(["frames", "/no/such.urdf"]) == 2
    assert "URDF file not found: '/no/such.urdf'" in capsys.readouterr().err
