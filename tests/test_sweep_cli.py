"""``rled-control sweep``: options make the spec, the command writes the table; bad input: 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rled_control.cli import build_parser, main
from rled_control.commands.sweep import spec_from_arguments
from rled_control.sweep import ArmBase, ConfigBase, SweepSpec, read_table

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
CASE2 = REPO / "configs" / "paper_case2.yaml"


def _spec(*argv: str) -> SweepSpec:
    return spec_from_arguments(build_parser().parse_args(["sweep", *argv]))


def test_options_build_the_spec() -> None:
    """Config files and an arm become bases; the axis options and --set become spec fields."""
    spec = _spec(
        str(CASE1),
        str(CASE2),
        "--robot", "ur5", "--tip", "tool0", "--target", "0.4", "0.2", "0.5",
        "--seeds", "4", "--kinematic-error", "0", "0.2", "--actuator-error", "0.3",
        "--mode", "sampled", "--horizon", "2", "--set", "controller.gains.k_p=150",
        "--set", "gains.alpha=4", "--time-limit", "30", "--no-collisions", "--name", "study",
    )  # fmt: skip
    assert spec.bases[:2] == (ConfigBase(config=CASE1), ConfigBase(config=CASE2))
    assert spec.bases[2] == ArmBase(robot="ur5", tip="tool0", target=(0.4, 0.2, 0.5))
    assert spec.seeds == 4 and spec.kinematic_error == (0.0, 0.2)
    assert spec.actuator_error == (0.3,) and spec.mode == ("sampled",)
    assert spec.overrides == {
        "horizon": 2.0,
        "simulation.max_wall_time": 30.0,
        "controller.gains.k_p": 150,
        "gains.alpha": 4,
    }
    assert spec.collisions is False
    assert spec.out_dir == Path("out") / "sweeps" / "study"


def test_options_replace_the_values_of_a_spec_file(tmp_path: Path) -> None:
    """With a spec file, an axis option replaces the spec's value; the rest is the file's."""
    path = tmp_path / "spec.yaml"
    path.write_text(f"bases: [{{config: {CASE1}}}]\nseeds: 10\nkinematic_error: [0.1]\n")
    spec = _spec(str(path), "--seeds", "2", "--out", str(tmp_path / "out"))
    assert spec.seeds == 2 and spec.kinematic_error == (0.1,)
    assert spec.out_dir == tmp_path / "out"


def test_the_command_writes_the_table_and_prints_the_headline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An in-process sweep (--workers 1) writes its files and prints the success table."""
    code = main(
        ["sweep", str(CASE1), "--kinematic-error", "0", "0.2", "--seeds", "2"]
        + ["--horizon", "0.3", "--set", "simulation.mode=sampled", "--workers", "1"]
        + ["--out", str(tmp_path), "--no-progress"]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "4 runs: 4 ok" in printed and "| kinematic_error |" in printed
    table = read_table(tmp_path)
    assert list(table["kinematic_error"]) == [0.0, 0.0, 0.2, 0.2]
    assert {path.name for path in tmp_path.iterdir()} >= {
        "runs.jsonl",
        "runs.parquet",
        "spec.yaml",
        "report.md",
        "success_rate.png",
        "settling_time.png",
        "final_error.png",
    }


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        ([], "say what to sweep"),
        (["--robot", "ur5", "--target", "0.4", "0.2", "0.5"], "also give --tip"),
        ([str(CASE1), "--set", "gains.kp=150"], "controller.gains.kp: unknown key 'kp'"),
        ([str(CASE1), "--set", "adapt=false"], "write 'controller.adapt'"),
        ([str(CASE1), "--kinematic-error", "1.5"], "kinematic_error[0]"),
        ([str(CASE1), "--seeds", "3"], "the seeds vary nothing"),
        ([str(CASE1), "--workers", "0"], "--workers must be >= 1"),
        ([str(REPO / "configs" / "none.yaml")], "scenario file not found"),
    ],
)
def test_bad_command_lines_exit_2_with_the_reason(
    argv: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Usage and spec errors print what was wrong and exit with status 2, running nothing."""
    assert main(["sweep", *argv, "--out", str(tmp_path / "out")]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "out" / "runs.jsonl").exists()


def test_a_spec_file_with_more_bases_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A spec file and a config file together are ambiguous: exit 2."""
    path = tmp_path / "spec.yaml"
    path.write_text(f"bases: [{{config: {CASE1}}}]\n")
    assert main(["sweep", str(path), str(CASE2)]) == 2
    assert "one sweep spec" in capsys.readouterr().err


#: A command line that runs rled-control with the sweep extra's packages unimportable, as
#: after a base install (``None`` in ``sys.modules`` makes ``import`` raise ImportError).
_WITHOUT_EXTRA = (
    "import sys\n"
    "for name in ('distributed', 'pandas', 'pyarrow'):\n"
    "    sys.modules[name] = None\n"
    "from rled_control.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


def test_without_the_sweep_extra_the_command_exits_2_before_any_run(tmp_path: Path) -> None:
    """A base install (no distributed, pandas, pyarrow): exit 2 with the install command.

    Checked first: no run is started (no log, no spec.yaml: --workers 1 would otherwise
    simulate every run before failing on the table), no traceback.
    """
    out = tmp_path / "out"
    command = [sys.executable, "-c", _WITHOUT_EXTRA, "sweep", str(CASE1), "--seeds", "2"]
    command += ["--kinematic-error", "0.1", "--horizon", "0.3", "--workers", "1"]
    command += ["--out", str(out), "--no-progress"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == 2, done.stderr
    assert "pip install 'rled-control[sweep]'" in done.stderr
    assert all(name in done.stderr for name in ("distributed", "pandas", "pyarrow"))
    assert "Traceback" not in done.stderr
    assert not (out / "runs.jsonl").exists() and not (out / "spec.yaml").exists()


@pytest.mark.parametrize(
    ("name", "what"),
    [
        ("spec.yaml", "spec"),
        ("runs.jsonl", "log of finished runs"),
        ("runs.parquet.partial", "table"),
    ],
)
def test_a_full_disk_names_the_file_that_could_not_be_written(
    name: str, what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A write that fails with ENOSPC (the file is /dev/full) exits 2 naming the file.

    /dev/full accepts the open and fails every write with the kernel's own "No space left on
    device", as a full disk does; the spec, the log (after the first run) and the table are
    each put there in turn.
    """
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    (tmp_path / name).symlink_to("/dev/full")
    code = main(
        ["sweep", str(CASE1), "--kinematic-error", "0.1", "--seeds", "2", "--horizon", "0.3"]
        + ["--set", "simulation.mode=sampled", "--workers", "1", "--out", str(tmp_path)]
        + ["--no-progress", "--no-report"]
    )
    assert code == 2
    shown = name.removesuffix(".partial")
    err = capsys.readouterr().err
    assert f"cannot write the sweep's {what} '{tmp_path / shown}': " in err
    assert "No space left on device" in err
