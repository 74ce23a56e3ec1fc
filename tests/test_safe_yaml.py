"""The bounded YAML loader (rled_control.support.safe_yaml) and every YAML read of the package.

A "billion laughs" document (nine levels of nine aliases: 9⁹ ≈ 3.9·10⁸ strings in 500 bytes)
given to ``rled-control run`` and ``rled-control sweep`` must be refused at load: exit 2 with
a message naming aliases, quickly and in bounded memory (before the loader, a 5 kB one took
more than 60 s and about 3 GB).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from rled_control.errors import ConfigError
from rled_control.scenario.loading import parse_yaml
from rled_control.support.safe_yaml import (
    MAX_EXPANDED_NODES,
    BoundedLoader,
    YAMLAliasError,
    load_yaml,
)
from rled_control.sweep.spec import SweepSpecError, load_sweep_spec

REPO = Path(__file__).resolve().parent.parent


def billion_laughs(levels: int = 9, last_key: str = "horizon") -> str:
    """Nine strings, then ``levels`` levels of nine aliases each of the level below."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for level in range(1, levels):
        lines.append(f"a{level}: &a{level} [{', '.join([f'*a{level - 1}'] * 9)}]")
    return "\n".join(lines) + f"\n{last_key}: *a{levels - 1}\n"


#: Runs the CLI and, at exit, writes the process's own peak resident memory (VmHWM, kB):
#: ``ru_maxrss`` of a child is at least its parent's RSS when it was spawned (Linux keeps the
#: high-water mark across exec), so under a large pytest process it measures pytest.
CLI_WITH_PEAK = """
import atexit, runpy, sys
PEAK_FILE = sys.argv[1]
def _peak():
    with open("/proc/self/status") as status:
        line = next(line for line in status if line.startswith("VmHWM:"))
    with open(PEAK_FILE, "w") as out:
        out.write(line.split()[1])
atexit.register(_peak)
sys.argv = ["rled-control", *sys.argv[2:]]
runpy.run_module("rled_control.cli", run_name="__main__")
"""


def run_cli(tmp_path: Path, *args: str) -> tuple[int, str, float, int]:
    """(exit code, stderr, wall time [s], peak resident memory [kB]) of the CLI in a child.

    The peak is the child's own high-water mark (``VmHWM``), read by the child at exit.
    """
    peak = tmp_path / "peak_kb.txt"
    command = [sys.executable, "-c", CLI_WITH_PEAK, str(peak), *args]
    errors = tmp_path / "stderr.txt"
    started = time.perf_counter()
    with errors.open("w") as stream:
        child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stream)
    try:
        child.wait(timeout=60)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()
        pytest.fail(f"{' '.join(args)} still ran after 60 s (the bomb was expanded)")
    seconds = time.perf_counter() - started
    return child.returncode, errors.read_text(), seconds, int(peak.read_text())


def test_the_loader_refuses_a_billion_laughs_before_building_it() -> None:
    """A billion-laughs document is a YAMLAliasError in milliseconds; its data is never built.

    The error carries the counts and the bound; the parse takes well under a second.
    """
    started = time.perf_counter()
    with pytest.raises(YAMLAliasError) as raised:
        load_yaml(billion_laughs())
    assert time.perf_counter() - started < 0.5
    assert raised.value.expanded_nodes == MAX_EXPANDED_NODES + 1
    assert raised.value.written_nodes < 100
    assert "aliases" in str(raised.value)
    assert isinstance(raised.value, yaml.YAMLError)


class _SmallBound(BoundedLoader):
    """The loader with a bound of 1,000 nodes (the same rule, a document small to parse)."""

    max_expanded_nodes = 1_000


def test_aliases_within_the_bound_and_plain_large_documents_load() -> None:
    """Aliases that expand modestly load as the safe loader loads them; so does a large file.

    A document without aliases is never refused, whatever its size (its size is the file's);
    with aliases, the same document expanded past the bound is.
    """
    text = "base: &b {k_p: 150.0, k_v: 30.0}\nfirst: *b\nsecond: {<<: *b, k_p: 200.0}\n"
    assert load_yaml(text) == yaml.safe_load(text)
    large = "values: [" + ", ".join(["1.0"] * 3000) + "]\n"
    assert len(yaml.load(large, Loader=_SmallBound)["values"]) == 3000  # noqa: S506
    aliased = "row: &r [" + ", ".join(["1.0"] * 100) + "]\nrows: [" + ", ".join(["*r"] * 20) + "]\n"
    with pytest.raises(YAMLAliasError):
        yaml.load(aliased, Loader=_SmallBound)  # noqa: S506
    assert len(load_yaml(aliased)["rows"]) == 20


def test_a_recursive_alias_and_deep_nesting_are_yaml_errors() -> None:
    """A collection that contains itself, and nesting too deep for the parser, are YAMLErrors.

    (Not a RecursionError traceback.)
    """
    with pytest.raises(YAMLAliasError, match="recursive"):
        load_yaml("a: &a [1, *a]\n")
    with pytest.raises(yaml.YAMLError, match="nested too deeply"):
        load_yaml("a: " + "[" * 1500 + "]" * 1500 + "\n")


def test_scenario_and_sweep_spec_loaders_refuse_the_bomb(tmp_path: Path) -> None:
    """Both file loaders turn the bomb into their own error (ConfigError, SweepSpecError)."""
    with pytest.raises(ConfigError, match="aliases"):
        parse_yaml(billion_laughs(), "bomb.yaml")
    spec = tmp_path / "spec.yaml"
    spec.write_text(billion_laughs(last_key="bases"))
    with pytest.raises(SweepSpecError, match="aliases"):
        load_sweep_spec(spec)


@pytest.mark.parametrize(
    ("command", "key"), [("run", "horizon"), ("sweep", "bases")], ids=["run", "sweep"]
)
def test_the_cli_refuses_a_billion_laughs_with_exit_2_quickly(
    tmp_path: Path, command: str, key: str
) -> None:
    """``run`` and ``sweep`` on a billion-laughs file: exit 2 naming aliases, fast, small.

    The child's wall time (interpreter start and imports included, on a shared machine) stays
    far below the minute the expansion took, and its peak memory below 400 MB (about 3 GB
    before).
    """
    path = tmp_path / f"{command}.yaml"
    path.write_text(billion_laughs(last_key=key))
    code, stderr, seconds, peak_kb = run_cli(
        tmp_path, command, str(path), "--out", str(tmp_path / "out")
    )
    assert code == 2, stderr
    assert "aliases" in stderr and str(path) in stderr
    assert "Traceback" not in stderr
    assert seconds < 20.0
    assert peak_kb < 400_000
    assert not (tmp_path / "out").exists()


def test_sweep_set_values_are_read_with_the_bounded_loader() -> None:
    """A ``sweep --set`` value is parsed by the bounded loader: a bomb there is a usage error."""
    from rled_control.commands.argument_types import assignment

    assert assignment("controller.gains.k_p=150") == ("controller.gains.k_p", 150)
    nine = ", ".join(["1"] * 9)
    value = f"[&a0 [{nine}]"
    for level in range(1, 9):
        value += f", &a{level} [{', '.join([f'*a{level - 1}'] * 9)}]"
    with pytest.raises(argparse.ArgumentTypeError, match="aliases"):
        assignment(f"x={value}]")


def test_every_yaml_read_of_the_package_goes_through_the_bounded_loader() -> None:
    """No module reads YAML with ``yaml.safe_load``/``yaml.load`` except the bounded loader's."""
    offenders = []
    for file in (REPO / "rled_control").rglob("*.py"):
        text = file.read_text(encoding="utf-8")
        for needle in ("yaml.safe_load(", "yaml.load(", "yaml.full_load(", "yaml.unsafe_load("):
            if needle in text and file.name not in ("safe_yaml.py", "loading.py"):
                offenders.append(f"{file.relative_to(REPO)}: {needle}")
    assert offenders == []
    assert "Loader=_StrictLoader" in (REPO / "rled_control/scenario/loading.py").read_text()
