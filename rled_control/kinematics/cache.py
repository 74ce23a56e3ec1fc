"""A regressor's generated code from the disk cache, trusted only when it reproduces its reference.

:func:`obtain_kernels` reads the cache entry of a key (:mod:`rled_control.kinematics.codegen`
keeps the files), checks that its payload describes the chain it should, loads its C library
(compiling it when missing or changed) or its Python code, and uses them only if they
reproduce the reference values stored with the payload; otherwise it builds the code afresh
(:func:`rled_control.kinematics.build.build_payload`) and writes the entry. Without a cache
folder the compiled libraries go to a per-process temporary folder.
"""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rled_control.errors import CacheWarning, UntrustedCacheError
from rled_control.kinematics import codegen
from rled_control.kinematics.build import build_payload, evaluate_all
from rled_control.kinematics.chain import SerialChain
from rled_control.support.cache_trust import check_trusted

__all__ = ["obtain_kernels", "symbolic_error", "trusted_cache"]

Array = np.ndarray


def _payload_matches(
    payload: Mapping[str, Any],
    chain: SerialChain,
    candidates: Sequence[str],
    nominal: Sequence[float],
) -> bool:
    """Shape and content checks of a cache payload against the chain it should describe."""
    try:
        names = list(payload["names"])
        values = dict(zip(candidates, nominal, strict=True))
        return bool(
            list(payload["candidates"]) == list(candidates)
            and list(payload["joint_names"]) == list(chain.joint_names)
            and payload["task_axes"] == chain.task_axes
            and set(names) <= set(candidates)
            and list(payload["theta_nominal"]) == [values[name] for name in names]
            and all(set(group) <= set(names) for group in payload["merged"])
            and set(payload["dropped"]) == set(candidates) - set(names)
            and isinstance(payload["python_source"], str)
            and isinstance(payload["c_source"], str)
            and isinstance(payload["reference"], dict)
        )
    except (KeyError, TypeError, ValueError):
        return False


def _reference_inputs(payload: Mapping[str, Any]) -> dict[str, Array]:
    reference = payload["reference"]
    return {k: np.array(reference[k], dtype=float) for k in ("q", "qd", "theta", "theta_dot")}


def _reproduces(
    kernels: codegen.PythonKernels | codegen.CKernels, payload: Mapping[str, Any]
) -> bool:
    """Whether the kernels reproduce the reference values stored in the payload."""
    try:
        inputs = _reference_inputs(payload)
        m, n, l = int(payload["m"]), int(payload["n"]), len(payload["names"])  # noqa: E741
        outputs = evaluate_all(kernels, inputs, m, n, l)
        for name, value in outputs.items():
            expected = np.array(payload["reference"]["outputs"][name], dtype=float)
            value = value.ravel()
            if value.shape != expected.shape:
                return False
            scale = 1.0 + float(np.max(np.abs(expected), initial=0.0))
            if not np.all(np.abs(value - expected) <= 1e-9 * scale):
                return False
        return True
    except Exception:  # noqa: BLE001 (anything wrong with cached code means: rebuild)
        return False


def _load_kernels(
    payload: dict[str, Any],
    directory: Path | None,
    key: str,
    backend: str,
    fresh: bool = False,
) -> tuple[codegen.PythonKernels | codegen.CKernels | None, dict[str, Any] | None]:
    """Kernels for a payload, compiling the C library if wanted; ``None`` if not trustworthy.

    Returns the kernels and the payload (updated when a library was compiled).
    """
    payload = dict(payload)
    if backend in ("auto", "c"):
        compiler = codegen.c_compiler()
        module_name = str(payload["c_module"])
        library_dir = directory if directory is not None else _private_build_dir()
        library = library_dir / f"{module_name}.so"
        if not library.is_file() and not os.access(library_dir, os.W_OK):
            library = _private_build_dir() / f"{module_name}.so"  # a read-only cache
        recorded = payload.get("library_sha256")
        try:
            usable = (
                recorded is not None
                and library.is_file()
                and codegen.sha256_file(library) == recorded
            )
            compile_seconds = 0.0
            if not usable:
                if compiler is None:
                    raise codegen.CompilationError(("cc",), "no C compiler or Python.h found")
                started = time.perf_counter()
                codegen.compile_c(str(payload["c_source"]), library, compiler)
                compile_seconds = time.perf_counter() - started
                payload["library_sha256"] = codegen.sha256_file(library)
                timings = dict(payload.get("timings", {}))
                timings["compile"] = compile_seconds
                payload["timings"] = timings
            kernels: codegen.PythonKernels | codegen.CKernels = codegen.CKernels(
                codegen.load_extension(library, module_name)
            )
            if _reproduces(kernels, payload):
                return kernels, payload
            if fresh:
                raise codegen.CompilationError(
                    ("<verification>",), "the compiled code disagrees with the Python code"
                )
        except (codegen.CompilationError, ImportError, OSError) as error:
            if backend == "c":
                raise
            warnings.warn(
                f"C backend unavailable ({error}); using the Python backend", stacklevel=4
            )
    try:
        kernels = codegen.PythonKernels(str(payload["python_source"]))
    except Exception:  # noqa: BLE001 (corrupt cached source: rebuild)
        return None, None
    if _reproduces(kernels, payload):
        return kernels, payload
    return None, None


def obtain_kernels(
    chain: SerialChain,
    candidates: Sequence[str],
    nominal: Sequence[float],
    directory: Path | None,
    key: str,
    backend: str,
) -> tuple[codegen.PythonKernels | codegen.CKernels, dict[str, Any], bool]:
    """Kernels and payload from the cache when intact, else freshly built (and cached)."""
    cached = codegen.read_entry(directory, key) if directory is not None else None
    if cached is not None and _payload_matches(cached, chain, candidates, nominal):
        kernels, payload = _load_kernels(cached, directory, key, backend)
        if kernels is not None and payload is not None:
            if directory is not None and payload.get("library_sha256") != cached.get(
                "library_sha256"
            ):
                _write(directory, key, payload)
            return kernels, payload, True
    built = build_payload(chain, candidates, nominal)
    kernels, payload = _load_kernels(built, directory, key, backend, fresh=True)
    if kernels is None or payload is None:
        raise symbolic_error("the freshly generated code does not reproduce its own reference")
    if directory is not None:
        _write(directory, key, payload)
    return kernels, payload, False


def symbolic_error(message: str) -> Exception:
    """A :class:`~rled_control.kinematics.symbolic.DerivationError` (imported lazily)."""
    from rled_control.kinematics.symbolic import DerivationError

    return DerivationError(message)


def _write(directory: Path, key: str, payload: Mapping[str, Any]) -> None:
    try:
        codegen.write_entry(directory, key, payload)
    except OSError as error:
        warnings.warn(f"could not write the regressor cache in {directory}: {error}", stacklevel=4)


@functools.cache
def _private_build_dir() -> Path:
    """A per-process temporary folder for compiled libraries when the cache is disabled."""
    folder = tempfile.mkdtemp(prefix="rled-control-kinematics-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return Path(folder)


def trusted_cache(directory: Path, key: str) -> Path | None:
    """``directory``, or ``None`` when it, entry ``key`` or its library is not the user's alone.

    ``None`` comes with a :class:`~rled_control.errors.CacheWarning` naming the path (the
    regressor is then generated again without the cache: :mod:`rled_control.kinematics.regressor`).
    """
    try:
        for path in (directory, directory / f"{key}.json"):
            if path.exists():
                check_trusted(path)
        entry = codegen.read_entry(directory, key)
        module = entry.get("c_module") if entry is not None else None
        if isinstance(module, str) and (directory / f"{module}.so").exists():
            check_trusted(directory / f"{module}.so")
    except UntrustedCacheError as error:
        warnings.warn(
            CacheWarning(f"{error}; the regressor is generated again without the cache"),
            stacklevel=5,
        )
        return None
    return directory
