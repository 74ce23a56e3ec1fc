"""Numeric code from the symbolic program, its compilation, and the on-disk cache.

Two backends evaluate the same straight-line program:

- ``python``: a generated module of straight-line functions on Python floats (``math.cos``,
  ``math.sin``) that return one NumPy array;
- ``c``: the same program as C, compiled with the system C compiler into a CPython extension
  (buffer protocol only, no NumPy headers), used when a compiler and ``Python.h`` exist.

Cache entries are JSON files named by a SHA-256 key of everything the code depends on. An
entry is trusted only if its folder, file and library are the user's alone
(:mod:`rled_control.support.cache_trust`, checked by :mod:`rled_control.kinematics.regressor`), its
format version, key and payload checksum match, the compiled library's checksum matches, and
the loaded code reproduces the reference values stored with it; anything else is rebuilt.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sysconfig
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import RLEDControlError
from rled_control.support.cache_trust import private_mode

if TYPE_CHECKING:
    import sympy as sp

    from rled_control.kinematics.symbolic import Program

#: Bumped whenever the generated code or the entry layout changes (invalidates old entries).
#: 2: the position regressor Y_h and the free position h_0 were added.
#: 3: the C module reports its functions' addresses (``addresses()``, for the compiled loop).
FORMAT_VERSION = 3

#: Names of the generated functions and the arguments each takes.
FUNCTION_ARGUMENTS: Mapping[str, tuple[str, ...]] = {
    "position": ("q", "th"),
    "jacobian": ("q", "th"),
    "regressor": ("q", "qd"),
    "free_velocity": ("q", "qd"),
    "jacobian_dot": ("q", "qd", "th", "thd"),
    "position_regressor": ("q",),
    "free_position": ("q",),
}

Array = np.ndarray
Kernel = Callable[..., Array]


def default_cache_dir() -> Path:
    """``$RLED_CONTROL_CACHE`` or ``~/.cache/rled-control/regressors``."""
    configured = os.environ.get("RLED_CONTROL_CACHE")
    if configured:
        return Path(configured).expanduser()
    return Path.home() / ".cache" / "rled-control" / "regressors"


# ---------------------------------------------------------------------------- printing
def _print(expr: sp.Expr, language: str) -> str:
    """Source text of a polynomial expression (sums and products of symbols and numbers)."""
    if expr.is_Symbol:
        return str(expr)
    if expr.is_Number:
        return _literal(float(expr))
    if expr.is_Add:
        text = ""
        for index, term in enumerate(expr.args):
            negative, body = _signed(term, language)
            if index == 0:
                text = f"-{body}" if negative else body
            else:
                text += f" - {body}" if negative else f" + {body}"
        return text
    if expr.is_Mul:
        negative, body = _signed(expr, language)
        return f"-{body}" if negative else body
    if expr.is_Pow and expr.exp.is_Integer and 1 < int(expr.exp) <= 4:
        base = _factor(expr.base, language)
        return "*".join([base] * int(expr.exp))
    raise ValueError(f"cannot print {expr!r} (type {type(expr).__name__}) as {language}")


def _literal(value: float) -> str:
    if not math.isfinite(value):
        raise ValueError(f"non-finite constant {value!r} in generated code")
    return repr(value)


def _factor(expr: sp.Expr, language: str) -> str:
    text = _print(expr, language)
    if expr.is_Add or (expr.is_Number and float(expr) < 0) or expr.is_Mul:
        return f"({text})"
    return text


def _signed(term: sp.Expr, language: str) -> tuple[bool, str]:
    """(is negative, text of the magnitude) of a product term."""
    if term.is_Number:
        value = float(term)
        return value < 0, _literal(abs(value))
    if not term.is_Mul:
        return False, _factor(term, language)
    coefficient, factors = term.as_coeff_mul()
    value = float(coefficient)
    parts = [_factor(f, language) for f in factors]
    if abs(value) != 1.0:
        parts.insert(0, _literal(abs(value)))
    return value < 0, "*".join(parts)


# ---------------------------------------------------------------------------- emission
@dataclass(frozen=True)
class FunctionSpec:
    """One generated function.

    Attributes:
        name: one of :data:`FUNCTION_ARGUMENTS`.
        arguments: argument name → the leaf symbols it holds, in order.
        constants: leaf symbols bound to constants (parameters that were dropped).
        outputs: output expressions, row-major.
        shape: the output array's shape.
    """

    name: str
    arguments: Mapping[str, Sequence[sp.Symbol]]
    constants: Mapping[sp.Symbol, float]
    outputs: Sequence[sp.Expr]
    shape: tuple[int, ...]


def emit_python(program: Program, specs: Sequence[FunctionSpec]) -> str:
    """A Python module defining each function of ``specs``."""
    out = [
        '"""Generated by rled_control.kinematics.codegen; do not edit."""',
        "from math import cos, sin",
        "from numpy import array",
        "",
    ]
    for spec in specs:
        used = {str(s) for s in program.leaves(spec.outputs)}
        args = ", ".join(spec.arguments)
        out.append(f"def {spec.name}({args}):")
        for arg, leaves in spec.arguments.items():
            if not leaves or not any(str(s) in used or _trig_used(s, used) for s in leaves):
                continue
            names = [str(s) if (str(s) in used or _trig_used(s, used)) else "_" for s in leaves]
            target = names[0] + "," if len(names) == 1 else ", ".join(names)
            out.append(f"    {target} = {arg}.tolist()")
        for symbol, value in spec.constants.items():
            if str(symbol) in used:
                out.append(f"    {symbol} = {_literal(value)}")
        for line in _trig_lines(used, "python"):
            out.append(f"    {line}")
        for index in program.closure(spec.outputs):
            symbol, expr = program.assignments[index]
            out.append(f"    {symbol} = {_print(expr, 'python')}")
        values = ", ".join(_print(e, "python") for e in spec.outputs)
        if len(spec.outputs) == 1:
            values += ","
        reshape = f".reshape({spec.shape[0]}, {spec.shape[1]})" if len(spec.shape) == 2 else ""
        out.append(f"    return array(({values}), dtype=float){reshape}")
        out.append("")
    return "\n".join(out) + "\n"


def _trig_used(symbol: sp.Symbol, used: set[str]) -> bool:
    name = str(symbol)
    if not name.startswith("q") or name.startswith("qd"):
        return False
    index = name[1:]
    return f"c{index}" in used or f"s{index}" in used


def _trig_lines(used: set[str], language: str) -> list[str]:
    lines = []
    for name in sorted(used, key=lambda n: (n[0], int(n[1:]) if n[1:].isdigit() else -1)):
        if name[0] in "cs" and name[1:].isdigit():
            function = "cos" if name[0] == "c" else "sin"
            prefix = "const double " if language == "c" else ""
            lines.append(f"{prefix}{name} = {function}(q{name[1:]});")
    return [line.rstrip(";") if language == "python" else line for line in lines]


def emit_c(program: Program, specs: Sequence[FunctionSpec], module_name: str) -> str:
    """C source of a CPython extension module ``module_name`` with each function of ``specs``.

    Each function takes its input arrays and one output array (C-contiguous float64 buffers
    of the right lengths) and fills the output.
    """
    out = [
        "/* Generated by rled_control.kinematics.codegen; do not edit. */",
        "#define PY_SSIZE_T_CLEAN",
        "#include <Python.h>",
        "#include <math.h>",
        "#include <stdint.h>",
        "#include <string.h>",
        "",
        "static int get_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t count, int writable,",
        "                      const char *what) {",
        "    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);",
        "    if (PyObject_GetBuffer(obj, view, flags) != 0) return -1;",
        "    size_t fl = view->format ? strlen(view->format) : 0;",
        "    if (view->itemsize != (Py_ssize_t)sizeof(double) || fl == 0",
        "        || view->format[fl - 1] != 'd'",
        "        || view->len != count * (Py_ssize_t)sizeof(double)) {",
        "        PyBuffer_Release(view);",
        "        PyErr_Format(PyExc_ValueError,",
        '                     "%s: expected %zd contiguous float64 values", what, count);',
        "        return -1;",
        "    }",
        "    return 0;",
        "}",
        "",
    ]
    methods = []
    for spec in specs:
        used = {str(s) for s in program.leaves(spec.outputs)}
        params = ", ".join(f"const double *{arg}" for arg in spec.arguments)
        out.append(f"static void k_{spec.name}({params}, double *out) {{")
        for arg, leaves in spec.arguments.items():
            out.append(f"    (void){arg};")
            for position, symbol in enumerate(leaves):
                if str(symbol) in used or _trig_used(symbol, used):
                    out.append(f"    const double {symbol} = {arg}[{position}];")
        for symbol, value in spec.constants.items():
            if str(symbol) in used:
                out.append(f"    const double {symbol} = {_literal(value)};")
        for line in _trig_lines(used, "c"):
            out.append(f"    {line}")
        for index in program.closure(spec.outputs):
            symbol, expr = program.assignments[index]
            out.append(f"    const double {symbol} = {_print(expr, 'c')};")
        for position, expr in enumerate(spec.outputs):
            out.append(f"    out[{position}] = {_print(expr, 'c')};")
        out.append("}")
        out.append("")
        arguments = list(spec.arguments)
        count = len(arguments) + 1
        sizes = [len(spec.arguments[a]) for a in arguments] + [len(spec.outputs)]
        names = [*arguments, "out"]
        out.append(
            f"static PyObject *py_{spec.name}(PyObject *self, PyObject *const *args, "
            "Py_ssize_t nargs) {"
        )
        out.append(f"    Py_buffer b[{count}];")
        out.append("    (void)self;")
        out.append(f"    if (nargs != {count}) {{")
        out.append(f'        PyErr_SetString(PyExc_TypeError, "{spec.name} takes {count} arrays");')
        out.append("        return NULL;")
        out.append("    }")
        for i, (name, size) in enumerate(zip(names, sizes, strict=True)):
            writable = 1 if name == "out" else 0
            out.append(
                f'    if (get_buffer(args[{i}], &b[{i}], {size}, {writable}, "{name}") != 0) {{'
            )
            for j in range(i):
                out.append(f"        PyBuffer_Release(&b[{j}]);")
            out.append("        return NULL;")
            out.append("    }")
        call = ", ".join(f"(const double *)b[{i}].buf" for i in range(count - 1))
        out.append(f"    k_{spec.name}({call}, (double *)b[{count - 1}].buf);")
        for i in range(count):
            out.append(f"    PyBuffer_Release(&b[{i}]);")
        out.append("    Py_RETURN_NONE;")
        out.append("}")
        out.append("")
        methods.append(
            f'    {{"{spec.name}", (PyCFunction)(void (*)(void))py_{spec.name}, '
            "METH_FASTCALL, NULL},"
        )
    # the raw C functions' addresses, for compiled code that calls them directly
    # (rled_control.compiled); the order is that of ``specs``
    entries = ", ".join(
        f'"{spec.name}", (unsigned long long)(uintptr_t)&k_{spec.name}' for spec in specs
    )
    out.append("static PyObject *py_addresses(PyObject *self, PyObject *unused) {")
    out.append("    (void)self;")
    out.append("    (void)unused;")
    out.append(f'    return Py_BuildValue("{{{",".join(["s:K"] * len(specs))}}}", {entries});')
    out.append("}")
    out.append("")
    methods.append('    {"addresses", (PyCFunction)py_addresses, METH_NOARGS, NULL},')
    out.append("static PyMethodDef methods[] = {")
    out.extend(methods)
    out.append("    {NULL, NULL, 0, NULL}")
    out.append("};")
    out.append("")
    out.append(
        f'static struct PyModuleDef module = {{PyModuleDef_HEAD_INIT, "{module_name}", '
        "NULL, -1, methods};"
    )
    out.append(f"PyMODINIT_FUNC PyInit_{module_name}(void) {{ return PyModule_Create(&module); }}")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- backends
class PythonKernels:
    """The generated Python functions, called with float64 arrays."""

    name = "python"

    def __init__(self, source: str) -> None:
        namespace: dict[str, Any] = {}
        exec(compile(source, "<rled_control generated regressor>", "exec"), namespace)  # noqa: S102
        self._functions = {n: namespace[n] for n in FUNCTION_ARGUMENTS if n in namespace}

    def __call__(self, name: str, shape: tuple[int, ...], *arrays: Array) -> Array:
        """Evaluate function ``name`` on ``arrays``; the result has ``shape``."""
        result: Array = self._functions[name](*arrays)
        return result


class CKernels:
    """The compiled C functions of an extension module."""

    name = "c"

    def __init__(self, module: ModuleType) -> None:
        self._functions = {name: getattr(module, name) for name in FUNCTION_ARGUMENTS}
        self._module = module

    def addresses(self) -> dict[str, int] | None:
        """The addresses of the compiled C functions by name, for code that calls them.

        Each ``k_<name>`` takes its input arrays as ``const double *`` and fills ``double
        *out`` (:func:`emit_c`); the module stays loaded for the process's lifetime.
        ``None`` for a module generated without them.
        """
        table = getattr(self._module, "addresses", None)
        return None if table is None else dict(table())

    def __call__(self, name: str, shape: tuple[int, ...], *arrays: Array) -> Array:
        """Evaluate function ``name`` on ``arrays``; the result has ``shape``."""
        out = np.empty(shape)
        self._functions[name](*arrays, out)
        return out


Kernels = PythonKernels | CKernels


def c_compiler() -> str | None:
    """The C compiler to use (``$CC``, ``cc`` or ``gcc``) and ``Python.h``, or ``None``."""
    include = sysconfig.get_paths().get("include")
    if not include or not (Path(include) / "Python.h").is_file():
        return None
    for candidate in (os.environ.get("CC"), "cc", "gcc"):
        if candidate:
            found = shutil.which(candidate)
            if found:
                return found
    return None


class CompilationError(RLEDControlError, RuntimeError):
    """The C backend is unavailable: no compiler, or the compiler failed (carries its output)."""

    def __init__(self, command: Sequence[str], output: str) -> None:
        self.command = tuple(command)
        self.output = output
        super().__init__(f"C compilation failed: {' '.join(command)}\n{output[-2000:]}")


def compile_c(source: str, target: Path, compiler: str) -> None:
    """Compile ``source`` into the shared library ``target`` (atomically replaced)."""
    include = sysconfig.get_paths()["include"]
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as work:
        source_path = Path(work) / "kernels.c"
        source_path.write_text(source)
        library = Path(work) / target.name
        command = [
            compiler,
            "-O1",  # as fast as -O2 here (the call overhead dominates), and compiles faster
            "-shared",
            "-fPIC",
            "-fno-strict-aliasing",
            f"-I{include}",
            "-o",
            str(library),
            str(source_path),
            "-lm",
        ]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise CompilationError(command, result.stdout + result.stderr)
        private_mode(library)
        os.replace(library, target)


def load_extension(path: Path, module_name: str) -> ModuleType:
    """Import the compiled extension module at ``path``."""
    loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
    spec = importlib.util.spec_from_file_location(module_name, str(path), loader=loader)
    if spec is None:
        raise ImportError(f"cannot load extension {path}")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


# ---------------------------------------------------------------------------- cache
def sha256_text(text: str) -> str:
    """Hex SHA-256 of UTF-8 text."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.cache
def generator_sha256() -> str:
    """SHA-256 of the modules that generate a cache entry (derivation, tests, emission).

    Part of every cache key: a cache shared by checkouts whose generators differ (branches
    of the same project, say) never hands one the other's code.
    """
    digest = hashlib.sha256()
    for name in ("symbolic.py", "identify.py", "codegen.py"):  # read, not imported (sympy)
        digest.update(Path(__file__).with_name(name).read_bytes())
    return digest.hexdigest()


def cache_key(fields: Mapping[str, Any]) -> str:
    """SHA-256 of the JSON of ``fields``, :data:`FORMAT_VERSION` and the generator's code."""
    text = json.dumps(
        {"format": FORMAT_VERSION, "generator": generator_sha256(), **fields},
        sort_keys=True,
        default=repr,
    )
    return sha256_text(text)


def _payload_checksum(payload: Mapping[str, Any]) -> str:
    return sha256_text(json.dumps(payload, sort_keys=True))


def read_entry(directory: Path, key: str) -> dict[str, Any] | None:
    """The payload of cache entry ``key``, or ``None`` if absent or not intact."""
    path = directory / f"{key}.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(record, dict) or record.get("format") != FORMAT_VERSION:
        return None
    payload = record.get("payload")
    if record.get("key") != key or not isinstance(payload, dict):
        return None
    if record.get("checksum") != _payload_checksum(payload):
        return None
    return payload


def write_entry(directory: Path, key: str, payload: Mapping[str, Any]) -> None:
    """Write cache entry ``key`` atomically (concurrent writers are safe).

    A folder created here is made writable by its owner alone (the cache is read only when
    it is, :mod:`rled_control.support.cache_trust`).
    """
    if not directory.is_dir():
        directory.mkdir(parents=True, exist_ok=True)
        private_mode(directory)
    record = {
        "format": FORMAT_VERSION,
        "key": key,
        "checksum": _payload_checksum(payload),
        "payload": payload,
    }
    handle, temporary = tempfile.mkstemp(dir=directory, prefix=f".{key}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w") as file:
            json.dump(record, file)
        os.replace(temporary, directory / f"{key}.json")
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
