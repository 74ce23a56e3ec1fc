"""Caches planted by another user are not run; read-only and damaged caches keep runs working.

The tests run as root, so they plant entries for real: files copied from a genuine cache and
``os.chown``-ed to uid 65534 (``nobody``), or given group/other write permission. Root
bypasses permission checks, so the read-only cache is tested two ways that really fail:
in-process, with the lock file's path taken by a folder (opening it for writing fails even
for root), and in a child process started through ``setpriv`` without the
``CAP_DAC_OVERRIDE``/``CAP_DAC_READ_SEARCH`` capabilities, for which a ``chmod a-w`` folder is
read-only as it is for any user.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rled_control.compiled import build
from rled_control.errors import CacheWarning, CompiledBackendUnavailableError
from rled_control.kinematics import codegen
from rled_control.kinematics.regressor import KinematicRegressor
from tests import spid_setup as paper

NOBODY = 65534
REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def genuine_kernel() -> build.KernelBuild:
    """The kernel of this machine, built or loaded in the default cache (skip without g++)."""
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    return build.load_kernel()[1]


def kernel_cache(genuine: build.KernelBuild, folder: Path) -> Path:
    """A copy of the genuine kernel's entry (.json and .so) in ``folder`` (the entry folder)."""
    folder.mkdir(parents=True)
    shutil.copy2(genuine.library, folder / genuine.library.name)
    shutil.copy2(genuine.library.parent / f"{genuine.key}.json", folder / f"{genuine.key}.json")
    return folder


@pytest.mark.parametrize(
    ("plant", "problem"),
    [
        (lambda f, g: os.chown(f / g.library.name, NOBODY, NOBODY), "owned by uid 65534"),
        (lambda f, g: os.chown(f / f"{g.key}.json", NOBODY, NOBODY), "owned by uid 65534"),
        (lambda f, g: os.chown(f, NOBODY, NOBODY), "owned by uid 65534"),
        (lambda f, g: os.chmod(f, 0o777), "writable by group and others"),
        (lambda f, g: os.chmod(f / g.library.name, 0o775), "writable by group"),
    ],
    ids=["library-nobody", "entry-nobody", "folder-nobody", "folder-0777", "library-0775"],
)
def test_a_kernel_cache_that_is_not_the_users_alone_is_not_loaded(
    genuine_kernel: build.KernelBuild, tmp_path: Path, plant: object, problem: str
) -> None:
    """A foreign-owned or group/other-writable folder, entry or library: kernel unavailable.

    The reason (and its CacheWarning) names the path, the owner or mode, and what to do.
    """
    folder = kernel_cache(genuine_kernel, tmp_path / "kernels")
    plant(folder, genuine_kernel)  # type: ignore[operator]
    with pytest.warns(CacheWarning, match=problem):
        with pytest.raises(CompiledBackendUnavailableError, match=problem) as raised:
            build.load_kernel(folder)
    assert str(folder) in raised.value.reason
    assert "set RLED_CONTROL_CACHE to a folder of your own" in raised.value.reason


@pytest.mark.slow
def test_a_damaged_kernel_falls_back_to_the_python_path_with_a_warning(
    genuine_kernel: build.KernelBuild, tmp_path: Path
) -> None:
    """A cached library that raises ImportError on load (its checksum recorded as it is).

    ``rled-control run`` takes the Python path, warns, prints no traceback, and its summary
    says why.
    """
    cache = tmp_path / "cache"
    folder = kernel_cache(genuine_kernel, cache / "kernels")
    library = folder / genuine_kernel.library.name
    library.write_bytes(b"\x7fELF not really" * 100)
    entry_path = folder / f"{genuine_kernel.key}.json"
    entry = json.loads(entry_path.read_text())
    entry["library_sha256"] = build._sha256_file(library)
    entry_path.write_text(json.dumps(entry))
    out = tmp_path / "out"
    config = REPO / "configs" / "paper_case1.yaml"
    command = [sys.executable, "-m", "rled_control.cli", "run", str(config), "--horizon", "0.2"]
    child = subprocess.run(
        [*command, "--out", str(out), "--no-figures", "--no-progress"],
        capture_output=True,
        text=True,
        env={**os.environ, "RLED_CONTROL_CACHE": str(cache)},
        timeout=300,
    )
    assert child.returncode in (0, 3), child.stderr
    assert "Traceback" not in child.stderr
    assert "CacheWarning" in child.stderr and "does not load" in child.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "python"
    assert "does not load" in summary["backend_reason"]


def test_a_read_only_kernel_cache_is_used_when_the_lock_cannot_be_created(
    genuine_kernel: build.KernelBuild, tmp_path: Path
) -> None:
    """The lock file's path is a folder (open for writing fails, even for root): loaded.

    Without the library, the same cache is a reason (with a warning), not an error exit.
    """
    folder = kernel_cache(genuine_kernel, tmp_path / "kernels")
    (folder / f"{genuine_kernel.key}.lock").mkdir()
    _, loaded = build.load_kernel(folder)
    assert loaded.from_cache and loaded.library == folder / genuine_kernel.library.name
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / f"{genuine_kernel.key}.lock").mkdir()
    with pytest.warns(CacheWarning, match="cannot be written"):
        with pytest.raises(CompiledBackendUnavailableError, match="holds no kernel"):
            build.load_kernel(empty)


def test_a_read_only_cache_is_used_by_a_process_that_cannot_write_it(
    genuine_kernel: build.KernelBuild, tmp_path: Path
) -> None:
    """``chmod a-w`` cache, read by a child without the capabilities that bypass modes.

    The child (``setpriv``, no CAP_DAC_OVERRIDE/READ_SEARCH) cannot create a file in the
    folder (checked first); it loads the kernel from the cache all the same.
    """
    if shutil.which("setpriv") is None or os.geteuid() != 0:
        pytest.skip("needs root and setpriv to drop the permission-bypassing capabilities")
    folder = kernel_cache(genuine_kernel, tmp_path / "cache" / "kernels")
    for path in (*folder.iterdir(), folder):
        path.chmod(path.stat().st_mode & 0o555)
    script = (
        "import sys; from pathlib import Path; from rled_control.compiled import build\n"
        "try:\n    (Path(sys.argv[1]) / 'probe').touch(); print('writable')\n"
        "except PermissionError:\n    print('read-only')\n"
        "print(build.load_kernel(Path(sys.argv[1]))[1].from_cache)\n"
    )
    child = subprocess.run(
        ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--",
         sys.executable, "-c", script, str(folder)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert child.returncode == 0, child.stderr
    assert child.stdout.split() == ["read-only", "True"]


# ------------------------------------------------------------------------------ regressor


@pytest.fixture(scope="module")
def genuine_regressor(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A regressor cache of the paper's arm: (folder, key)."""
    folder = tmp_path_factory.mktemp("regressors")
    regressor = KinematicRegressor(paper.arm(), cache_dir=folder, backend="python")
    return folder, regressor.build_info.key


def planted(genuine: tuple[Path, str], folder: Path, marker: Path) -> Path:
    """The genuine entry with code that writes ``marker`` added to its Python source."""
    source, key = genuine
    payload = codegen.read_entry(source, key)
    assert payload is not None
    payload["python_source"] += (
        f"\nimport pathlib\npathlib.Path({str(marker)!r}).write_text('ran')\n"
    )
    codegen.write_entry(folder, key, payload)
    return folder / f"{key}.json"


@pytest.mark.parametrize(
    "plant",
    [
        lambda entry: os.chown(entry, NOBODY, NOBODY),
        lambda entry: os.chmod(entry, 0o666),
        lambda entry: os.chmod(entry.parent, 0o777),
    ],
    ids=["entry-nobody", "entry-0666", "folder-0777"],
)
def test_a_planted_regressor_entry_is_not_run_and_the_regressor_is_generated_again(
    genuine_regressor: tuple[Path, str], tmp_path: Path, plant: object
) -> None:
    """Another user's (or an open) entry's Python source never runs; the build goes on.

    The regressor is generated without the cache (a CacheWarning names the entry), equals
    the genuine one, and the planted entry is left as it was.
    """
    marker = tmp_path / "marker"
    entry = planted(genuine_regressor, tmp_path / "cache", marker)
    plant(entry)  # type: ignore[operator]
    before = entry.read_bytes()
    with pytest.warns(CacheWarning, match="generated again without the cache"):
        regressor = KinematicRegressor(paper.arm(), cache_dir=tmp_path / "cache", backend="python")
    assert not marker.exists()
    assert not regressor.build_info.from_cache and regressor.build_info.cache_file is None
    assert entry.read_bytes() == before
    genuine = KinematicRegressor(paper.arm(), cache_dir=genuine_regressor[0], backend="python")
    assert regressor.names == genuine.names


def test_the_users_own_regressor_entry_is_used(
    genuine_regressor: tuple[Path, str], tmp_path: Path
) -> None:
    """The same entry, the user's alone (0600 in a 0755 folder), is loaded from the cache."""
    marker = tmp_path / "marker"
    planted(genuine_regressor, tmp_path / "cache", marker)
    regressor = KinematicRegressor(paper.arm(), cache_dir=tmp_path / "cache", backend="python")
    assert regressor.build_info.from_cache and marker.exists()
