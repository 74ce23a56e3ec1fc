"""One arm vocabulary on the command line: ``--urdf PATH | --robot NAME`` (+ positional URDF).

Each command that takes an arm (``run``, ``info``, ``frames``, ``regressor``) gives the same
result for every spelling of the same arm, and refuses both or neither.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rled_control.arm.model import example_robot_data_urdf
from rled_control.cli import build_parser
from rled_control.commands.scenario_options import scenario_from_arguments

from .arms import PAPER_URDF
from .test_cli_run import run_cli

UR5_URDF = str(example_robot_data_urdf("ur5")[0])
PENDULUM_URDF = str(example_robot_data_urdf("double_pendulum")[0])


def without_timings(text: str) -> list[str]:
    """The regressor's output without its build and evaluation timing lines."""
    return [line for line in text.splitlines() if not line.startswith(("build:", "evaluation"))]


SPELLINGS = {
    "frames": (
        ["frames", "--robot", "ur5"],
        ["frames", "--urdf", UR5_URDF],
        ["frames", UR5_URDF],
    ),
    "info": (
        ["info", "--robot", "ur5", "--tip", "tool0"],
        ["info", "--urdf", UR5_URDF, "--tip", "tool0"],
        ["info", UR5_URDF, "--tip", "tool0"],
    ),
    "regressor": tuple(
        [*source, "--tip", "link2", "--task-axes", "yz", "--no-cache", "--backend", "python"]
        for source in (
            ["regressor", "--robot", "double_pendulum"],
            ["regressor", "--urdf", PENDULUM_URDF],
            ["regressor", PENDULUM_URDF],
        )
    ),
}


@pytest.mark.parametrize("command", list(SPELLINGS))
def test_every_spelling_of_one_arm_prints_the_same(command: str) -> None:
    """--robot NAME, --urdf PATH and the positional URDF give the same output, exit 0."""
    outputs = []
    for argv in SPELLINGS[command]:
        code, stdout, stderr = run_cli(*argv)
        assert code == 0, (argv, stderr)
        outputs.append(without_timings(stdout))
    assert outputs[0] == outputs[1] == outputs[2]
    assert len(outputs[0]) > 3


def test_run_builds_the_same_scenario_from_either_spelling() -> None:
    """`run --robot ur5` and `run --urdf <ur5.urdf>` build the same motors, gains and start.

    The scenario names the robot in the first case and the file in the second; --lock is
    recorded in both. Without the path (``--no-path``): the file's meshes are not found here
    (no ``--package-dir``), so its planner checks no self-collision and may choose another
    goal than the robot's.
    """
    common = ["--tip", "tool0", "--target", "0.3", "0.2", "0.4", "--lock", "wrist_3_joint=0.5"]
    common.append("--no-path")
    scenarios = []
    for source in (["--robot", "ur5"], ["--urdf", UR5_URDF]):
        args = build_parser().parse_args(["run", *source, *common])
        scenarios.append(scenario_from_arguments(args)[0])
    by_robot, by_urdf = scenarios
    assert by_robot.robot.example_robot_data == "ur5" and by_robot.robot.urdf is None
    assert by_urdf.robot.urdf == Path(UR5_URDF)
    for scenario in scenarios:
        assert dict(scenario.robot.locked_joints) == {"wrist_3_joint": 0.5}
    assert by_robot.controller == by_urdf.controller
    assert by_robot.actuators == by_urdf.actuators
    assert by_robot.initial_state == by_urdf.initial_state


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["frames", "--robot", "ur5", "--urdf", UR5_URDF], "not allowed with argument"),
        (["frames", UR5_URDF, "--robot", "ur5"], "not allowed with argument"),
        (["frames"], "one of the arguments URDF --urdf --robot is required"),
        (["info", "--robot", "ur5", "--urdf", UR5_URDF, "--tip", "tool0"], "not allowed with"),
        (["info", "--tip", "tool0"], "one of the arguments URDF --urdf --robot is required"),
        (["regressor", UR5_URDF, "--urdf", UR5_URDF, "--tip", "tool0"], "not allowed with"),
        (["regressor", "--tip", "tool0"], "one of the arguments URDF --urdf --robot is required"),
        (
            ["run", "--robot", "ur5", "--urdf", UR5_URDF, "--tip", "tool0", "--target", "0", "0"],
            "argument --urdf: not allowed with argument --robot",
        ),
        (["run", "--tip", "tool0", "--target", "0.3", "0.2", "0.4"], "say what to run"),
        (
            ["info", "--robot", "ur5", "--tip", "tool0", "--package-dir", "/tmp"],
            "--package-dir applies to --urdf",
        ),
        (["info", "--robot", "ur5", "--tip", "tool0", "--lock", "elbow"], "expected JOINT=VALUE"),
        (
            ["regressor", "--robot", "ur5", "--tip", "tool0", "--lock", "elbow_joint=inf"],
            "expected JOINT=VALUE with a finite value",
        ),
    ],
)
def test_both_or_neither_arm_source_is_an_error(argv: list[str], message: str) -> None:
    """Two sources, no source, or mismatched arm options: exit 2 with the reason."""
    code, stdout, stderr = run_cli(*argv)
    assert code == 2
    assert message in stderr
    assert "Traceback" not in stderr


def test_info_lists_links_whose_inertia_no_rigid_body_has(tmp_path: Path) -> None:
    """The paper's arm with link1's izz raised past ixx + iyy (0.6 > 0.27): info names the link."""
    text = PAPER_URDF.read_text()
    izz = text.index('izz="', text.index('<link name="link1"')) + len('izz="')
    urdf = tmp_path / "bad_inertia.urdf"
    urdf.write_text(text[:izz] + "0.6" + text[text.index('"', izz) :])
    with pytest.warns(UserWarning, match="link 'link1'"):
        code, stdout, _ = run_cli("info", "--urdf", str(urdf), "--tip", "tip", "--task-axes", "xy")
    assert code == 0
    assert "inertia      link 'link1': violates the triangle inequality" in stdout
