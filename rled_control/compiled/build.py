"""The compiled closed-loop kernel: its toolchain, its compilation, and its on-disk cache.

The kernel (``kernel/`` beside this module: ``closed_loop.cpp`` and the headers of its parts)
is one translation unit, the same for every arm and controller: the arm's Pinocchio model and
the run's parameters are handed to it at run time (:mod:`rled_control.compiled.describe`).
Its header of float layouts, ``layout.hpp``, is generated from the declarations of
:mod:`rled_control.compiled.packing` into the build folder beside the sources. It is compiled
once per machine with the system's C++ compiler against the Pinocchio headers and
``libpinocchio_default`` of the ``pin`` wheel and Eigen's headers (the ``cmeel-eigen``
wheel, a dependency), into a CPython extension module, and cached by the SHA-256 of
everything the binary depends on: every source and header (the generated one included), the
compiler and its version, the flags, the Pinocchio version, the header folders and the
Python ABI. An entry is trusted only if its metadata matches the key and the library's own
checksum. Concurrent builders (sweep workers) take a file lock: one compiles, the others
load its result. A failed build is remembered under the same key with the compiler's output,
so that each process does not try again (delete the entry's ``.json`` to retry).

The cache runs code, so it is used only when it is the user's alone
(:mod:`rled_control.support.cache_trust`): the folder, the entry and the library must be owned by
the current user and not writable by group or others. Otherwise, and when a cached library does not
load (an ``ImportError``), the kernel is unavailable with that reason, and a
:class:`~rled_control.errors.CacheWarning` says it too: the run takes the Python path. A
read-only cache (a shared, prepared one) is used as it is when it holds the kernel (without
the lock, which cannot be created there, and which no writer needs: nobody can write it);
without the kernel it is a reason like the others.

Nothing here decides whether a run uses the kernel: :mod:`rled_control.compiled.selection`
does, and falls back to the Python path with the reason when :func:`load_kernel` raises
:class:`CompiledBackendUnavailableError`.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import shutil
import subprocess
import sysconfig
import tempfile
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from rled_control.errors import CacheWarning, CompiledBackendUnavailableError, UntrustedCacheError
from rled_control.support.cache_trust import check_trusted, private_mode

__all__ = [
    "KERNEL_DIR",
    "KERNEL_SOURCE",
    "LAYOUT_HEADER",
    "KernelBuild",
    "Toolchain",
    "kernel_cache_dir",
    "kernel_sources",
    "load_kernel",
    "toolchain",
]

#: The folder of the kernel's C++ sources (every ``*.cpp`` and ``*.hpp`` there is read).
KERNEL_DIR = Path(__file__).with_name("kernel")
#: The kernel's translation unit (the module; it includes the parts' headers).
KERNEL_SOURCE = KERNEL_DIR / "closed_loop.cpp"
#: The name of the generated header of float layouts, written beside the sources.
LAYOUT_HEADER = "layout.hpp"
#: The extension module's name (its ``PyInit_`` symbol).
MODULE_NAME = "rled_closed_loop"
#: Bumped when the cache entry's layout changes.
ENTRY_FORMAT = 2
#: Preprocessor definitions Pinocchio's CMake targets require of their users, and the
#: switch that makes the kernel call the algorithms instantiated in libpinocchio_default.
DEFINITIONS = (
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
)
#: -O2; no -march (Eigen's alignment must be the wheel's) and no fused multiply-add
#: contraction or fast-math (the kernel follows the Python path's arithmetic).
FLAGS = ("-O2", "-std=c++17", "-shared", "-fPIC", "-fno-strict-aliasing", "-ffp-contract=off")


@dataclass(frozen=True)
class Toolchain:
    """What compiling the kernel needs, as found on this machine.

    Attributes:
        compiler: the C++ compiler (``$CXX``, ``c++``, ``g++`` or ``clang++``).
        compiler_version: the first line of its ``--version``.
        python_include: the folder of ``Python.h``.
        pinocchio_include: the folder holding ``pinocchio/`` (and Boost's headers).
        eigen_include: the folder holding ``Eigen/``.
        library_dir: the folder of ``libpinocchio_default.so``.
        pinocchio_version: the version of the ``pinocchio`` module.
    """

    compiler: str
    compiler_version: str
    python_include: str
    pinocchio_include: str
    eigen_include: str
    library_dir: str
    pinocchio_version: str

    def command(self, source: Path, target: Path) -> list[str]:
        """The compiler's command line for ``source`` → the shared library ``target``."""
        return [
            self.compiler,
            *FLAGS,
            *(f"-D{definition}" for definition in DEFINITIONS),
            f"-I{self.python_include}",
            f"-I{self.pinocchio_include}",
            f"-I{self.eigen_include}",
            "-o",
            str(target),
            str(source),
            f"-L{self.library_dir}",
            "-lpinocchio_default",
            f"-Wl,-rpath,{self.library_dir}",
        ]


@dataclass(frozen=True)
class KernelBuild:
    """How the loaded kernel came to be.

    Attributes:
        from_cache: whether the library was loaded from the cache (no compilation).
        compile_seconds: the wall time of its compilation, when it was compiled [s].
        load_seconds: the wall time of finding, checking and loading it in this process [s].
        library: the shared library.
        key: the cache key.
    """

    from_cache: bool
    compile_seconds: float
    load_seconds: float
    library: Path
    key: str


def kernel_cache_dir() -> Path:
    """``$RLED_CONTROL_CACHE/kernels`` or ``~/.cache/rled-control/kernels``."""
    configured = os.environ.get("RLED_CONTROL_CACHE")
    if configured:
        return Path(configured).expanduser() / "kernels"
    return Path.home() / ".cache" / "rled-control" / "kernels"


def _compiler() -> str | None:
    for candidate in (os.environ.get("CXX"), "c++", "g++", "clang++"):
        if candidate:
            found = shutil.which(candidate)
            if found:
                return found
    return None


def _pinocchio_prefix() -> tuple[Path, str]:
    """The install prefix of the ``pinocchio`` module's headers and library, and its version."""
    try:
        import pinocchio
    except ImportError as error:  # pragma: no cover (a dependency)
        raise CompiledBackendUnavailableError(f"Pinocchio cannot be imported: {error}") from None
    version = str(getattr(pinocchio, "__version__", "unknown"))
    for folder in Path(pinocchio.__file__).resolve().parents:
        headers = folder / "include" / "pinocchio" / "config.hpp"
        if headers.is_file() and (folder / "lib" / "libpinocchio_default.so").is_file():
            return folder, version
    raise CompiledBackendUnavailableError(
        f"Pinocchio's C++ headers and libpinocchio_default.so were not found above "
        f"{pinocchio.__file__} (the pin wheel ships them under cmeel.prefix/)"
    )


def _eigen_include(prefix: Path) -> Path | None:
    for folder in (prefix / "include" / "eigen3", Path("/usr/include/eigen3")):
        if (folder / "Eigen" / "Core").is_file():
            return folder
    return None


@functools.cache
def toolchain() -> Toolchain:
    """The toolchain found on this machine (memoised per process).

    Raises:
        CompiledBackendUnavailableError: no C++ compiler, no ``Python.h``, no Pinocchio headers or
            library, or no Eigen headers; the reason names what is missing and how to get it.
    """
    compiler = _compiler()
    if compiler is None:
        raise CompiledBackendUnavailableError("no C++ compiler found ($CXX, c++, g++ or clang++)")
    python_include = sysconfig.get_paths().get("include")
    if not python_include or not (Path(python_include) / "Python.h").is_file():
        raise CompiledBackendUnavailableError(
            f"Python.h not found in {python_include!r} (install the Python development headers)"
        )
    prefix, version = _pinocchio_prefix()
    eigen = _eigen_include(prefix)
    if eigen is None:
        raise CompiledBackendUnavailableError(
            f"Eigen's headers were not found in {prefix / 'include' / 'eigen3'} or "
            "/usr/include/eigen3 (pip install cmeel-eigen)"
        )
    try:
        run = subprocess.run(
            [compiler, "--version"], capture_output=True, text=True, check=False, timeout=30
        )
        compiler_version = (run.stdout or run.stderr).splitlines()[0] if run.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError, IndexError):
        compiler_version = ""
    if not compiler_version:
        raise CompiledBackendUnavailableError(f"the C++ compiler {compiler} does not run")
    return Toolchain(
        compiler=compiler,
        compiler_version=compiler_version,
        python_include=str(python_include),
        pinocchio_include=str(prefix / "include"),
        eigen_include=str(eigen),
        library_dir=str(prefix / "lib"),
        pinocchio_version=version,
    )


def _sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def kernel_sources() -> dict[str, str]:
    """Every file the kernel's compilation reads, by name: its sources and the generated header.

    The sources are the ``*.cpp`` and ``*.hpp`` of :data:`KERNEL_DIR`; the header
    :data:`LAYOUT_HEADER` is generated from :mod:`rled_control.compiled.packing`.

    Raises:
        CompiledBackendUnavailableError: the sources are missing (an install without them).
    """
    from rled_control.compiled.packing import kernel_header

    paths = sorted([*KERNEL_DIR.glob("*.cpp"), *KERNEL_DIR.glob("*.hpp")])
    if KERNEL_SOURCE not in paths:
        raise CompiledBackendUnavailableError(
            f"the kernel's source {KERNEL_SOURCE} is missing (the package was installed "
            "without its package data)"
        )
    sources = {path.name: path.read_text() for path in paths}
    if LAYOUT_HEADER in sources:
        raise CompiledBackendUnavailableError(
            f"{KERNEL_DIR / LAYOUT_HEADER} must not exist: the header is generated at build time"
        )
    sources[LAYOUT_HEADER] = kernel_header()
    return sources


def cache_key(tools: Toolchain, sources: dict[str, str]) -> str:
    """The SHA-256 of everything the compiled library depends on (``sources``: by file name)."""
    fields = {
        "format": ENTRY_FORMAT,
        "sources_sha256": {
            name: hashlib.sha256(text.encode("utf-8")).hexdigest()
            for name, text in sorted(sources.items())
        },
        "toolchain": tools.__dict__,
        "flags": list(FLAGS),
        "definitions": list(DEFINITIONS),
        "abi": sysconfig.get_config_var("EXT_SUFFIX"),
    }
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode("utf-8")).hexdigest()


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[OSError | None]:
    """An exclusive lock on ``path`` (created) for the duration of the block.

    Yields ``None`` when locked, or the ``OSError`` that kept the lock file from being
    opened (a read-only cache): the block then runs unlocked and must not write.
    """
    try:
        handle = open(path, "a")  # noqa: SIM115 (closed below, after the block)
    except OSError as error:
        yield error
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield None
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _unavailable(reason: str) -> CompiledBackendUnavailableError:
    """The error for a cache problem, said also as a :class:`CacheWarning` (module docstring)."""
    warnings.warn(CacheWarning(f"{reason}; the Python path computes the run"), stacklevel=3)
    return CompiledBackendUnavailableError(reason)


def _check(path: Path) -> None:
    """Refuse a cache folder or file that is not the user's alone (when it exists)."""
    try:
        check_trusted(path)
    except FileNotFoundError:
        return
    except UntrustedCacheError as error:
        raise _unavailable(str(error)) from None


def _read_entry(path: Path, key: str) -> dict[str, object] | None:
    try:
        entry = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != key:
        return None
    return entry


def _write_entry(path: Path, entry: dict[str, object]) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w") as file:
            json.dump(entry, file)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _compile(tools: Toolchain, sources: dict[str, str], library: Path) -> float:
    """Compile ``sources`` into ``library`` (atomically replaced); the compile time [s]."""
    with tempfile.TemporaryDirectory(dir=library.parent) as work:
        for name, text in sources.items():
            (Path(work) / name).write_text(text)
        source_path = Path(work) / KERNEL_SOURCE.name
        target = Path(work) / library.name
        command = tools.command(source_path, target)
        started = time.perf_counter()
        try:
            result = subprocess.run(command, capture_output=True, text=True, check=False)
        except OSError as error:
            raise CompiledBackendUnavailableError(
                f"the C++ compiler could not start: {error}"
            ) from None
        seconds = time.perf_counter() - started
        if result.returncode != 0:
            output = (result.stdout + result.stderr)[-3000:]
            raise CompiledBackendUnavailableError(
                f"compiling the kernel failed ({' '.join(command[:2])} ...):\n{output}"
            )
        private_mode(target)
        os.replace(target, library)
    return seconds


def _load(library: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(MODULE_NAME, str(library))
    spec = importlib.util.spec_from_file_location(MODULE_NAME, str(library), loader=loader)
    if spec is None:  # pragma: no cover (a file path always has a spec)
        raise CompiledBackendUnavailableError(f"cannot load the kernel {library}")
    try:
        module = importlib.util.module_from_spec(spec)  # dlopen: a damaged file fails here
        loader.exec_module(module)
    except ImportError as error:
        raise _unavailable(
            f"the kernel {library} does not load ({error}); delete it to rebuild it"
        ) from None
    return module


def _obtain(directory: Path) -> tuple[ModuleType, KernelBuild]:
    started = time.perf_counter()
    tools = toolchain()
    sources = kernel_sources()
    key = cache_key(tools, sources)
    entry_path = directory / f"{key}.json"
    library = directory / f"{MODULE_NAME}-{key[:24]}.so"
    compile_seconds = 0.0
    from_cache = True
    with _locked(directory / f"{key}.lock") as unlocked:
        _check(entry_path)
        _check(library)
        entry = _read_entry(entry_path, key)
        if entry is not None and entry.get("failed"):
            raise CompiledBackendUnavailableError(
                f"{entry.get('reason')} (remembered in {entry_path}; delete it to retry)"
            )
        usable = (
            entry is not None
            and library.is_file()
            and entry.get("library_sha256") == _sha256_file(library)
        )
        if not usable and unlocked is not None:
            raise _unavailable(
                f"the kernel cache {directory} holds no kernel for this toolchain and cannot "
                f"be written ({unlocked}); make it writable, or set RLED_CONTROL_CACHE to a "
                "folder of your own"
            )
        if not usable:
            from_cache = False
            try:
                compile_seconds = _compile(tools, sources, library)
            except CompiledBackendUnavailableError as error:
                _write_entry(entry_path, {"key": key, "failed": True, "reason": error.reason})
                raise
            _write_entry(
                entry_path,
                {
                    "key": key,
                    "failed": False,
                    "library_sha256": _sha256_file(library),
                    "compile_seconds": compile_seconds,
                    "toolchain": tools.__dict__,
                },
            )
    module = _load(library)
    build = KernelBuild(
        from_cache=from_cache,
        compile_seconds=compile_seconds,
        load_seconds=time.perf_counter() - started - compile_seconds,
        library=library,
        key=key,
    )
    return module, build


@functools.cache
def _cached(directory: Path) -> tuple[ModuleType, KernelBuild]:
    return _obtain(directory)


def load_kernel(cache_dir: Path | None = None) -> tuple[ModuleType, KernelBuild]:
    """The kernel's extension module, compiled on first use and cached (memoised per process).

    Args:
        cache_dir: the cache folder; :func:`kernel_cache_dir` by default.

    Returns:
        The module and how it came to be (:class:`KernelBuild`).

    Raises:
        CompiledBackendUnavailableError: no toolchain, a failed (or remembered failed) compilation,
            a library that does not load, a cache that is not the user's alone, or a
            read-only cache without the kernel; the reason says which (the last three are
            also a :class:`~rled_control.errors.CacheWarning`).
    """
    directory = (kernel_cache_dir() if cache_dir is None else Path(cache_dir)).resolve()
    if not directory.is_dir():
        try:
            directory.mkdir(parents=True, exist_ok=True)
            private_mode(directory)
        except OSError as error:
            raise CompiledBackendUnavailableError(
                f"the kernel cache {directory} is not writable: {error}"
            ) from None
    _check(directory)
    return _cached(directory)
