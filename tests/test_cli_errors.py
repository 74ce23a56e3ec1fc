"""Bad paths, files and arguments on every command: one-line errors with exit status 2.

Each test runs ``rled-control`` in-process through :func:`rled_control.cli.main` and checks
the exit status, that standard error is exactly one line naming what was wrong (never a
traceback), and that nothing was written where nothing should be.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rled_control.commands.run import NOT_REACHED
from rled_control.results.result import SimulationResult
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper
from tests.test_cli_run import run_cli as run_cli_text

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
PAPER_URDF = REPO / "robots" / "urdf" / "liu_poignet_2link.urdf"


def run_cli(*argv: object) -> tuple[int, str, str]:
    """``rled-control ARGV`` in-process (arguments as strings): (exit code, stdout, stderr)."""
    return run_cli_text(*(str(argument) for argument in argv))


def one_line_error(code: int, stderr: str, command: str) -> str:
    """Assert exit 2 and a single ``rled-control COMMAND: error: ...`` line; return it."""
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert "Traceback" not in stderr
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"rled-control {command}: error: "), stderr
    return lines[0]


@pytest.fixture(scope="module")
def saved_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short result file of the paper's case 1 (0.05 s)."""
    result = run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), 0.05, progress=False
    )
    return result.save(tmp_path_factory.mktemp("result") / "result.npz")


# ------------------------------------------------------------------ run: output paths


def test_out_naming_an_existing_file_is_refused_before_simulating(tmp_path: Path) -> None:
    """--out FILE: 'it exists and is not a folder'; the file is left as it was."""
    target = tmp_path / "taken"
    target.write_text("mine")
    line = one_line_error(*run_cli("run", CASE1, "--out", target, "--horizon", "0.01")[::2], "run")
    assert (
        f"cannot write the output folder (--out) '{target}': it exists and is not a folder" in line
    )
    assert target.read_text() == "mine"


@pytest.mark.parametrize(
    "command",
    [
        ["compare", CASE1, "--horizon", "0.01", "--controllers", "spid"],
        ["sweep", CASE1, "--kinematic-error", "0.1", "--seeds", "1", "--workers", "1"],
    ],
    ids=["compare", "sweep"],
)
def test_compare_and_sweep_check_out_before_running(command: list[object], tmp_path: Path) -> None:
    """`compare` and `sweep` refuse --out FILE as `run` does, before any run; the file is kept."""
    target = tmp_path / "taken"
    target.write_text("mine")
    started = time.perf_counter()
    line = one_line_error(*run_cli(*command, "--out", target)[::2], str(command[0]))
    assert (
        f"cannot write the output folder (--out) '{target}': it exists and is not a folder" in line
    )
    assert target.read_text() == "mine"
    assert time.perf_counter() - started < 30


def test_out_under_a_file_is_refused(tmp_path: Path) -> None:
    """--out FILE/sub: names the file that is in the way."""
    (tmp_path / "file").write_text("")
    code, _, stderr = run_cli("run", CASE1, "--out", tmp_path / "file" / "sub", "--horizon", "0.01")
    line = one_line_error(code, stderr, "run")
    assert f"'{tmp_path / 'file'}' is a file, not a folder" in line


def test_out_that_cannot_be_created_gives_the_system_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A folder the system refuses to create (here: mkdir raises EACCES) is one line, exit 2."""
    real_mkdir = Path.mkdir

    def refuse(self: Path, *args: object, **kwargs: object) -> None:
        if self.name == "locked":
            raise PermissionError(13, "Permission denied", str(self))
        real_mkdir(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "mkdir", refuse)
    code, _, stderr = run_cli("run", CASE1, "--out", tmp_path / "locked", "--horizon", "0.01")
    line = one_line_error(code, stderr, "run")
    assert line.endswith(f"'{tmp_path / 'locked'}': Permission denied")


@pytest.mark.parametrize("where", ["folder", "under-a-file"])
def test_html_target_is_checked_before_simulating(where: str, tmp_path: Path) -> None:
    """--html naming a folder, or under a file, fails at once: no output folder is created."""
    (tmp_path / "file").write_text("")
    html = tmp_path if where == "folder" else tmp_path / "file" / "page.html"
    out = tmp_path / "out"
    start = time.perf_counter()
    code, _, stderr = run_cli("run", CASE1, "--out", out, "--html", html)
    line = one_line_error(code, stderr, "run")
    assert "cannot write the HTML file (--html)" in line
    assert not out.exists()
    assert time.perf_counter() - start < 10.0  # the 10 s scenario was not simulated


# ------------------------------------------------------------- export, play: result files


def _pickled(path: Path) -> None:
    np.savez(path, format=np.array([{"a": 1}], dtype=object))


@pytest.mark.parametrize("command", ["export", "play"])
@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, "result file not found: '{path}'"),
        (
            lambda p: p.write_text("hello\n"),
            "'{path}' is not a rled-control result file: it is not",
        ),
        (lambda p: p.write_bytes(b""), "'{path}' is not a rled-control result file: it is not"),
        (_pickled, "'{path}' is not a rled-control result file: field 'format' holds pickled"),
        (lambda p: p.mkdir(), "'{path}' is not a rled-control result file: it is a folder"),
    ],
    ids=["missing", "text", "empty", "pickled", "folder"],
)
def test_a_file_that_is_not_a_result_is_one_line(
    command: str, make: object, message: str, tmp_path: Path
) -> None:
    """MISSING.npz, a text or empty x.npz, pickled objects, a folder: exit 2, one line.

    The message says the file is not a result file and never suggests ``allow_pickle``.
    """
    path = tmp_path / "x.npz"
    make(path)  # type: ignore[operator]
    argv = [command, path] + ([tmp_path / "out.html"] if command == "export" else [])
    line = one_line_error(*run_cli(*argv)[::2], command)
    assert message.format(path=path) in line
    assert "allow_pickle" not in line and "pickle.load" not in line
    assert not (tmp_path / "out.html").exists()


@pytest.mark.parametrize("where", ["folder", "under-a-file"])
def test_export_to_an_unwritable_html_target_is_one_line(
    where: str, saved_result: Path, tmp_path: Path
) -> None:
    """``export RESULT FOLDER``, or ``RESULT FILE/page.html``: exit 2, one line."""
    (tmp_path / "file").write_text("")
    html = tmp_path if where == "folder" else tmp_path / "file" / "page.html"
    line = one_line_error(*run_cli("export", saved_result, html)[::2], "export")
    assert "cannot write the HTML file" in line


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["export", "{result}", "{tmp}/o.html", "--fps", "-1"], "invalid fps = -1.0"),
        (["export", "{result}", "{tmp}/o.html", "--speed", "0"], "invalid speed = 0.0"),
        (["export", "{result}", "{tmp}/o.html", "--fps", "abc"], "argument --fps: invalid float"),
        (["play", "{result}", "--speed", "nan"], "invalid speed = nan"),
        (["export", "{result}", "{tmp}/o.html", "--fps", "1e9"], "would have 5e+07 frames"),
        (["export", "{result}", "{tmp}/o.html", "--speed", "1e-9"], "at most 1,000,000"),
        (["play", "{result}", "--port", "-5"], "argument --port: a port lies in 1..65535"),
        (["play", "{result}", "--port", "70000"], "argument --port: a port lies in 1..65535"),
        (
            ["play", "{result}", "--once", "--browser-timeout", "-1"],
            "argument --browser-timeout: must be a finite number > 0",
        ),
    ],
    ids=[
        "fps<0",
        "speed=0",
        "fps-text",
        "speed-nan",
        "fps-huge",
        "speed-tiny",
        "port<0",
        "port>65535",
        "timeout<0",
    ],
)
def test_malformed_playback_numbers_are_one_line(
    argv: list[str], message: str, saved_result: Path, tmp_path: Path
) -> None:
    """Bad fps, speed, port or browser timeout: exit 2, no server, no file, at once.

    (A negative --browser-timeout used to wait forever; a port outside 1..65535 was a
    traceback from the server process; an fps or speed asking for 10⁷ frames or more ran out
    of memory.)
    """
    filled = [a.format(result=saved_result, tmp=tmp_path) for a in argv]
    code, _, stderr = run_cli(*filled)
    assert code == 2 and "Traceback" not in stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith(f"rled-control {argv[0]}: error: ") and message in last
    assert not (tmp_path / "o.html").exists()


# -------------------------------------------------------------- run: scenario inputs


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.write_bytes(b"\xff\xfe\x00bad"), "not UTF-8 text"),
        (lambda p: p.mkdir(), "is a folder, not a scenario file"),
    ],
    ids=["binary", "folder"],
)
def test_a_config_that_is_not_text_is_one_line(make: object, message: str, tmp_path: Path) -> None:
    """A binary file or a folder given as CONFIG: exit 2 naming the file (was a traceback)."""
    path = tmp_path / "scenario.yaml"
    make(path)  # type: ignore[operator]
    line = one_line_error(*run_cli("run", path, "--out", tmp_path / "o")[::2], "run")
    assert message in line and str(path) in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--q0", "0.1"], "invalid --q0 = [0.1]: give 2 values, one per joint"),
        (["--q0", "nan", "0"], "argument --q0: expected a finite number, got 'nan'"),
        (["--seed", "-1"], "argument --seed: a seed is an integer >= 0, got -1"),
        (["--target", "0.5", "inf"], "argument --target: expected a finite number"),
        (["--horizon", "inf"], "argument --horizon: expected a finite number"),
        (["--horizon", "1e-300"], "argument --horizon: must be at least 1e-06 seconds"),
    ],
    ids=["q0-length", "q0-nan", "seed<0", "target-inf", "horizon-inf", "horizon-tiny"],
)
def test_malformed_arm_options_are_one_line(extra: list[str], message: str, tmp_path: Path) -> None:
    """A wrong-length or non-finite --q0, a negative seed, inf: exit 2 (were tracebacks)."""
    code, _, stderr = run_cli(
        "run",
        "--urdf",
        PAPER_URDF,
        "--tip",
        "tip",
        "--task-axes",
        "xy",
        "--target",
        "0.5",
        "0.55",
        "--out",
        tmp_path / "o",
        *extra,
    )
    assert code == 2 and "Traceback" not in stderr
    assert message in stderr.strip().splitlines()[-1]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "text",
    [
        "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/><limit lower='abc' upper='1'/></joint></robot>",
        "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/><limit lower='1' upper='-1'/></joint></robot>",
    ],
    ids=["limit-text", "limit-inverted"],
)
@pytest.mark.parametrize("command", ["frames", "info", "regressor", "run"])
def test_bad_joint_limits_are_one_line_on_every_command(
    command: str, text: str, tmp_path: Path
) -> None:
    """A URDF <limit> that is not numbers or has lower > upper: exit 2 on every command."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    argv: list[object] = {
        "frames": ["frames", urdf],
        "info": ["info", urdf, "--tip", "b", "--task-axes", "x"],
        "regressor": ["regressor", urdf, "--tip", "b", "--task-axes", "x", "--no-cache"],
        "run": ["run", "--urdf", urdf, "--tip", "b", "--task-axes", "x", "--target", "0.1"],
    }[command]
    line = one_line_error(*run_cli(*argv)[::2], command)
    assert "malformed URDF" in line and "joint 'j'" in line and "limit" in line


@pytest.mark.parametrize("command", ["frames", "info", "regressor"])
def test_a_binary_urdf_is_one_line(command: str, tmp_path: Path) -> None:
    """A binary file given as URDF: 'not UTF-8 text', exit 2 (was UnicodeDecodeError)."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(b"\xff\xfe\x00<robot/>")
    argv: list[object] = [command, urdf] + ([] if command == "frames" else ["--tip", "a"])
    line = one_line_error(*run_cli(*argv)[::2], command)
    assert "not UTF-8 text" in line


# ------------------------------------------------------------- run: CONFIG with arm options


@pytest.mark.parametrize(
    ("extra", "flags"),
    [
        (["--tip", "tip"], "--tip"),
        (["--task-axes", "x"], "--task-axes"),
        (["--kinematic-error", "0.2"], "--kinematic-error"),
        (["--actuator-error", "0.2"], "--actuator-error"),
        (["--seed", "3"], "--seed"),
        (["--kinematic-error", "0.2", "--seed", "3"], "--kinematic-error and --seed"),
    ],
)
def test_arm_options_without_meaning_for_a_config_are_refused(
    extra: list[str], flags: str, tmp_path: Path
) -> None:
    """--tip, --task-axes and the estimate-drawing options with CONFIG: exit 2, nothing written."""
    out = tmp_path / "o"
    code, _, stderr = run_cli("run", CASE1, "--out", out, *extra)
    line = one_line_error(code, stderr, "run")
    assert f"{flags} cannot apply to CONFIG" in line
    assert not out.exists()


def test_mode_q0_target_and_gravity_apply_to_a_config_and_are_recorded(tmp_path: Path) -> None:
    """--mode, --q0, --target, --gravity change the config's scenario; scenario.yaml has them.

    The run's record agrees (mode, q0, target, gravity), and running the written
    scenario.yaml again repeats the run exactly.
    """
    out = tmp_path / "o"
    code, _, stderr = run_cli(
        "run",
        CASE1,
        "--out",
        out,
        "--horizon",
        "0.02",
        "--no-figures",
        "--no-progress",
        "--mode",
        "sampled",
        "--q0",
        "0.3",
        "1.2",
        "--target",
        "0.6",
        "0.5",
        "--gravity",
        "0",
        "-9.0",
        "0",
    )
    assert code == NOT_REACHED, stderr  # in 0.02 s the target is not reached
    written = yaml.safe_load((out / "scenario.yaml").read_text())
    assert written["simulation"]["mode"] == "sampled"
    assert written["initial_state"]["q0"] == [0.3, 1.2] and written["initial_state"]["X0"] is None
    assert written["target"] == [0.6, 0.5]
    assert written["robot"]["gravity"] == [0.0, -9.0, 0.0]
    result = SimulationResult.load(out / "result.npz")
    assert result.record.simulation.mode == "sampled"
    np.testing.assert_array_equal(result.q[0], [0.3, 1.2])
    np.testing.assert_array_equal(result.X_d, [0.6, 0.5])
    assert result.record.arm.gravity == (0.0, -9.0, 0.0)
    again = tmp_path / "again"
    code, _, stderr = run_cli(
        "run", out / "scenario.yaml", "--out", again, "--no-figures", "--no-progress"
    )
    assert code == NOT_REACHED, stderr
    np.testing.assert_array_equal(SimulationResult.load(again / "result.npz").q, result.q)


def test_mode_continuous_on_a_config_with_noise_is_a_config_error(tmp_path: Path) -> None:
    """--mode continuous on a config with measurement noise: the schema's own error, exit 2."""
    data = yaml.safe_load(CASE1.read_text())
    data["robot"]["urdf"] = str(PAPER_URDF)
    data["simulation"]["mode"] = "sampled"
    data["simulation"]["noise"] = {"position_std": 1e-5, "velocity_std": 0.0, "seed": 1}
    config = tmp_path / "noisy.yaml"
    config.write_text(yaml.safe_dump(data))
    code, _, stderr = run_cli("run", config, "--mode", "continuous", "--out", tmp_path / "o")
    line = one_line_error(code, stderr, "run")
    assert f"{config} with --mode" in line and "measurement noise needs mode: sampled" in line


# ------------------------------------------------------------------- the record's size


def test_cli_refuses_a_record_that_would_not_fit_and_writes_nothing(tmp_path: Path) -> None:
    """``run CONFIG --horizon HUGE``: exit 2 in well under the run's time, no folder."""
    out = tmp_path / "o"
    start = time.perf_counter()
    horizon = f"{paper.record_overflowing_horizon():.6g}"
    code, _, stderr = run_cli("run", CASE1, "--horizon", horizon, "--out", out)
    line = one_line_error(code, stderr, "run")
    assert "the record of this run would not fit in memory" in line
    assert "lower simulation.output_rate to at most" in line and "or the horizon" in line
    assert not out.exists()
    assert time.perf_counter() - start < 10.0


def test_under_an_address_space_limit_the_run_is_refused_not_killed(tmp_path: Path) -> None:
    """With ``ulimit -v`` 4 GB, --horizon 1e5 is refused naming the limit (was MemoryError)."""
    limit = 4 * 10**9

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    child = subprocess.run(
        [
            sys.executable,
            "-m",
            "rled_control.cli",
            "run",
            str(CASE1),
            "--horizon",
            "1e5",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        preexec_fn=limited,
        timeout=120,
        cwd=REPO,
    )
    line = one_line_error(child.returncode, child.stderr, "run")
    assert "the address-space limit (ulimit -v)" in line
    assert not (tmp_path / "o").exists()


def test_a_tip_on_the_joint_axis_is_one_line(tmp_path: Path) -> None:
    """``run`` on a tip that never moves along the task axes: exit 2 (was ZeroDivisionError)."""
    urdf = tmp_path / "axis.urdf"
    urdf.write_text(
        "<robot name='axis'><link name='base'/><link name='arm'><inertial><mass value='1'/>"
        "<origin xyz='0.2 0 0'/><inertia ixx='0.01' iyy='0.01' izz='0.01' ixy='0' ixz='0' "
        "iyz='0'/></inertial></link><link name='tip'/><joint name='j' type='revolute'>"
        "<parent link='base'/><child link='arm'/><axis xyz='0 0 1'/>"
        "<limit lower='-2' upper='2' effort='10' velocity='2'/></joint>"
        "<joint name='t' type='fixed'><parent link='arm'/><child link='tip'/>"
        "<origin xyz='0 0 0.3'/></joint></robot>"
    )
    out = tmp_path / "o"
    argv = ["run", "--urdf", urdf, "--tip", "tip", "--task-axes", "z", "--target", "0.3"]
    line = one_line_error(*run_cli(*argv, "--out", out)[::2], "run")
    assert "the tip 'tip' does not move along the task axes 'z'" in line
    assert not out.exists()
