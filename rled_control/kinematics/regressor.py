r"""The kinematic regressor :math:`Y_J` of a serial URDF chain (paper Property 1, eq. (3)).

.. math::

    \hat J(q, \theta)\,\dot q = Y_J(q, \dot q)\,\theta + Y_0(q, \dot q), \qquad
    h(q, \theta) = Y_h(q)\,\theta + h_0(q)

:math:`\theta` holds the origin translations of the chain's joints (``<joint>.x|y|z``), fixed
joints and the tip's own offset included; :math:`Y_0` is the part free of them (nonzero only
with prismatic joints, or when some translations are declared known). The position itself is
affine in the same θ: :math:`Y_h = \partial h/\partial\theta` (the *position regressor*, free
of θ, with :math:`\dot Y_h = Y_J`) and :math:`h_0 = h(q, 0)`; the composite adaptation of
:mod:`rled_control.controllers.spid.law` uses them. The regressor is derived
symbolically once per chain (:mod:`rled_control.kinematics.symbolic`), turned into numeric
code and cached on disk (:mod:`rled_control.kinematics.codegen`).

The cache holds code that runs here, so it is used only when the folder, the entry and its
compiled library are the user's alone (:mod:`rled_control.cache_trust`). Otherwise the
regressor is generated again without the cache, as with ``cache_dir=False``, and a
:class:`~rled_control.errors.CacheWarning` names the path: the run goes on (the regressor
has no other path to fall back to, and generating it again takes seconds), and nothing is
read from, run from or written to the untrusted cache.

A :class:`KinematicRegressor` keeps only the chain it parsed and the generated code: no
reference to the :class:`~rled_control.arm.model.ArmModel` nor to any Pinocchio object, so a
controller that holds one cannot read the true kinematics or dynamics.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rled_control.arm.urdf import UrdfDescription, parse_urdf, read_urdf_file
from rled_control.cache_trust import check_trusted
from rled_control.errors import CacheWarning, InvalidParameterError, UntrustedCacheError
from rled_control.kinematics import codegen
from rled_control.kinematics.chain import SerialChain, chain_of_description

Array = np.ndarray

#: Backends accepted by :class:`KinematicRegressor`.
BACKENDS = ("auto", "c", "python")


class ArmLike(Protocol):
    """What :class:`KinematicRegressor` reads from an arm (e.g. an ``ArmModel``)."""

    @property
    def urdf_text(self) -> str: ...  # noqa: D102

    @property
    def urdf(self) -> UrdfDescription: ...  # noqa: D102

    @property
    def urdf_path(self) -> Path: ...  # noqa: D102

    @property
    def tip(self) -> str: ...  # noqa: D102

    @property
    def task_axes(self) -> str: ...  # noqa: D102

    @property
    def joint_names(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def locked_joints(self) -> Mapping[str, float]: ...  # noqa: D102


@dataclass(frozen=True)
class BuildInfo:
    """How a regressor came to be.

    Attributes:
        from_cache: whether the code was loaded from the disk cache.
        seconds: wall time of the construction from the parsed URDF, the chain walk included [s].
        symbolic_seconds: time of the sympy derivation [s] (0 when cached).
        codegen_seconds: time of identifiability tests and code emission [s] (0 when cached).
        compile_seconds: time of the C compilation [s] (0 when cached or not compiled).
        backend: ``"c"`` or ``"python"``.
        key: the cache key.
        cache_file: the cache entry, or ``None`` when no cache is used.
        assignments: number of assignments of the generated straight-line program.
    """

    from_cache: bool
    seconds: float
    symbolic_seconds: float
    codegen_seconds: float
    compile_seconds: float
    backend: str
    key: str
    cache_file: Path | None
    assignments: int


def _vector(value: Any, size: int, name: str) -> Array:
    array = np.ascontiguousarray(value, dtype=np.float64)
    if array.shape != (size,):
        raise InvalidParameterError(name, value, f"must be a vector of shape ({size},)")
    return array


class KinematicRegressor:
    r"""Symbolically derived task map, Jacobian and kinematic regressor of a serial chain.

    .. math::

        X = \hat h(q, \theta) = Y_h(q)\theta + h_0(q), \quad
        \hat J = \frac{\partial \hat h}{\partial q}, \quad
        \hat J(q, \theta)\dot q = Y_J(q, \dot q)\theta + Y_0(q, \dot q)

    Args:
        arm: the arm (an ``ArmModel``); its ``urdf`` (the structure it parsed on loading,
            not parsed again here), ``urdf_text`` (for the cache key), ``urdf_path``, ``tip``,
            ``task_axes``, ``joint_names`` and ``locked_joints`` are read, nothing is kept.
        parameters: translation components ``<joint>.x|y|z`` to treat as unknown; by default
            every nonzero one on the chain. The others are known constants.
        cache_dir: cache folder; default ``$RLED_CONTROL_CACHE`` or
            ``~/.cache/rled-control/regressors``. ``False`` disables the cache; a cache
            that is not the user's alone is not used (module docstring).
        backend: ``"auto"`` (compiled C when a compiler is available, else Python), ``"c"``
            (required) or ``"python"``.

    Attributes:
        names: parameter names ``<urdf joint>.x|y|z``, chain order, shape (l,).
        theta_nominal: their URDF values [m], shape (l,).
        dropped: requested parameters left out because their regressor column is identically
            zero (e.g. offsets before the first moving joint): not identifiable from Ẋ.
        merged: groups of parameters with identical columns: only their sum is identifiable.
        rank: rank of Y_J over random samples (≤ l).
        joint_names: the joint vector's joints, shape (n,).
        task_axes: task axes, e.g. ``"xy"``; ``m = len(task_axes)``.
        tip: the tip frame.
        build_info: timings and cache details (:class:`BuildInfo`).

    Raises:
        UrdfParseError, UnknownFrameError, UnsupportedChainError: see
            :func:`~rled_control.kinematics.chain.parse_chain`.
        InvalidParameterError: an unknown or repeated parameter name, or a bad backend.
    """

    def __init__(
        self,
        arm: ArmLike,
        parameters: Sequence[str] | None = None,
        cache_dir: str | os.PathLike[str] | bool | None = None,
        backend: str = "auto",
    ) -> None:
        self._setup(
            description=arm.urdf,
            urdf_text=arm.urdf_text,
            tip=str(arm.tip),
            task_axes=str(arm.task_axes),
            joint_names=tuple(str(name) for name in arm.joint_names),
            locked_joints={str(k): float(v) for k, v in dict(arm.locked_joints).items()},
            parameters=parameters,
            cache_dir=cache_dir,
            backend=backend,
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        tip: str,
        task_axes: str = "xyz",
        locked_joints: Mapping[str, float] | None = None,
        parameters: Sequence[str] | None = None,
        cache_dir: str | os.PathLike[str] | bool | None = None,
        backend: str = "auto",
    ) -> KinematicRegressor:
        """Regressor of the chain base → ``tip`` of a URDF file, without loading Pinocchio.

        The joint vector is the chain's unlocked moving joints, base first (as ``ArmModel``).

        Raises:
            UrdfNotFoundError: the file does not exist (or is a folder).
            UrdfParseError: the file is not text.
        """
        urdf_path = Path(path).expanduser()
        _, text = read_urdf_file(urdf_path)
        return cls.from_urdf_text(
            text,
            tip,
            task_axes=task_axes,
            locked_joints=locked_joints,
            parameters=parameters,
            cache_dir=cache_dir,
            backend=backend,
            source=str(urdf_path),
        )

    @classmethod
    def from_urdf_text(
        cls,
        urdf_text: str,
        tip: str,
        task_axes: str = "xyz",
        locked_joints: Mapping[str, float] | None = None,
        parameters: Sequence[str] | None = None,
        cache_dir: str | os.PathLike[str] | bool | None = None,
        backend: str = "auto",
        source: str = "<urdf>",
    ) -> KinematicRegressor:
        """Regressor of the chain base → ``tip`` of URDF text (see :meth:`from_urdf`)."""
        regressor = cls.__new__(cls)
        regressor._setup(
            description=parse_urdf(urdf_text, source),
            urdf_text=urdf_text,
            tip=tip,
            task_axes=task_axes,
            joint_names=None,
            locked_joints=dict(locked_joints or {}),
            parameters=parameters,
            cache_dir=cache_dir,
            backend=backend,
        )
        return regressor

    # ------------------------------------------------------------------ construction
    def _setup(
        self,
        *,
        description: UrdfDescription,
        urdf_text: str,
        tip: str,
        task_axes: str,
        joint_names: tuple[str, ...] | None,
        locked_joints: dict[str, float],
        parameters: Sequence[str] | None,
        cache_dir: str | os.PathLike[str] | bool | None,
        backend: str,
    ) -> None:
        start = time.perf_counter()
        if backend not in BACKENDS:
            raise InvalidParameterError("backend", backend, f"must be one of {list(BACKENDS)}")
        chain = chain_of_description(description, tip, task_axes, locked_joints, joint_names)
        candidates = _candidates(chain, parameters)
        on_path_locked = {
            j.name: j.locked_value for j in chain.joints if j.locked_value is not None
        }
        key = codegen.cache_key(
            {
                "urdf_sha256": codegen.sha256_text(urdf_text),
                "tip": tip,
                "task_axes": task_axes,
                "parameters": list(candidates),
                "joint_names": list(chain.joint_names),
                "locked": {name: repr(value) for name, value in sorted(on_path_locked.items())},
            }
        )
        directory: Path | None
        if cache_dir is False:
            directory = None
        elif cache_dir is None or cache_dir is True:
            directory = codegen.default_cache_dir()
        else:
            directory = Path(cache_dir).expanduser()
        if directory is not None:
            directory = _trusted_cache(directory, key)

        nominal = [chain.translation_value(name) for name in candidates]
        kernels, payload, from_cache = _obtain(chain, candidates, nominal, directory, key, backend)

        self._kernels = kernels
        self._chain = chain
        self.names: tuple[str, ...] = tuple(payload["names"])
        self.theta_nominal: Array = np.array(payload["theta_nominal"], dtype=float)
        self.theta_nominal.setflags(write=False)
        self.dropped: tuple[str, ...] = tuple(payload["dropped"])
        self.merged: tuple[tuple[str, ...], ...] = tuple(tuple(g) for g in payload["merged"])
        self.rank: int = int(payload["rank"])
        self.joint_names: tuple[str, ...] = chain.joint_names
        self.task_axes: str = chain.task_axes
        self.tip: str = chain.tip
        self.n: int = chain.n
        self.m: int = chain.m
        self.l: int = len(self.names)  # noqa: E741 (the paper's symbol)
        timings = payload["timings"] if not from_cache else {}
        self.build_info = BuildInfo(
            from_cache=from_cache,
            seconds=time.perf_counter() - start,
            symbolic_seconds=float(timings.get("symbolic", 0.0)),
            codegen_seconds=float(timings.get("codegen", 0.0)),
            compile_seconds=float(timings.get("compile", 0.0)),
            backend=kernels.name,
            key=key,
            cache_file=(directory / f"{key}.json") if directory is not None else None,
            assignments=int(payload["assignments"]),
        )
        self._frozen = True

    def __setattr__(self, name: str, value: Any) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"KinematicRegressor is immutable; cannot set '{name}'")
        object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ numeric API
    @property
    def chain(self) -> SerialChain:
        """The parsed serial chain (URDF structure only)."""
        return self._chain

    @property
    def backend(self) -> str:
        """The evaluating backend, ``"c"`` or ``"python"``."""
        return self._kernels.name

    def c_function_addresses(self) -> dict[str, int] | None:
        """The compiled C functions' addresses by name, or ``None`` with the Python backend.

        For compiled code that evaluates the same functions without Python
        (:mod:`rled_control.compiled`): ``position``, ``jacobian``, ``regressor``,
        ``free_velocity``, ``jacobian_dot``, each filling its last (``double *``) argument.
        """
        if isinstance(self._kernels, codegen.CKernels):
            return self._kernels.addresses()
        return None

    def position(self, q: Array, theta: Array) -> Array:
        r"""Task position :math:`\hat h(q, \theta)` [m], shape (m,)."""
        return self._kernels(
            "position", (self.m,), _vector(q, self.n, "q"), _vector(theta, self.l, "theta")
        )

    def jacobian(self, q: Array, theta: Array) -> Array:
        r"""Task Jacobian :math:`\hat J(q, \theta) = \partial \hat h/\partial q`, shape (m, n)."""
        return self._kernels(
            "jacobian", (self.m, self.n), _vector(q, self.n, "q"), _vector(theta, self.l, "theta")
        )

    def Y(self, q: Array, qd: Array) -> Array:  # noqa: N802 (the paper's symbol)
        r"""Kinematic regressor :math:`Y_J(q, \dot q) = \partial(\hat J\dot q)/\partial\theta`.

        Shape (m, l); :math:`\hat J(q,\theta)\dot q = Y_J\theta + Y_0` for every θ (eq. (3)).
        """
        return self._kernels(
            "regressor", (self.m, self.l), _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        )

    def Y0(self, q: Array, qd: Array) -> Array:  # noqa: N802 (the paper's symbol)
        r"""Parameter-free part :math:`Y_0(q, \dot q)` of :math:`\hat J\dot q`, shape (m,)."""
        return self._kernels(
            "free_velocity", (self.m,), _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        )

    def Y_h(self, q: Array) -> Array:  # noqa: N802 (the paper's symbol)
        r"""Position regressor :math:`Y_h(q) = \partial \hat h/\partial\theta`, shape (m, l).

        The task position is affine in θ (each translation enters the chain once, times a
        product of rotations):

        .. math::

            \hat h(q, \theta) = Y_h(q)\,\theta + h_0(q), \qquad
            \frac{d}{dt} Y_h(q) = Y_J(q, \dot q), \qquad \frac{d}{dt} h_0(q) = Y_0(q, \dot q).

        The columns follow :attr:`names`. Parameters in :attr:`dropped` have a *constant*
        (q-independent, possibly nonzero) Y_h column, since their Y_J column is identically
        zero: they are not in θ and enter :meth:`h0` at their URDF values, so a wrong value
        there would show up as a constant offset of h that no θ can explain. A group in
        :attr:`merged` keeps one column per member, as in :meth:`Y`: their Y_J columns
        coincide, so their Y_h columns differ by a constant vector at most (identical in the
        usual case, e.g. two offsets along the same link axis, where h too sees only their
        sum). Derived symbolically and checked to be free of θ (DESIGN.md section 5).
        """
        return self._kernels("position_regressor", (self.m, self.l), _vector(q, self.n, "q"))

    def h0(self, q: Array) -> Array:
        r"""Parameter-free part :math:`h_0(q) = \hat h(q, 0)` of the task position [m], (m,).

        It holds the terms of :math:`\hat h` that no parameter in :attr:`names` multiplies:
        prismatic displacements and the translations in :attr:`dropped` (or known, when
        ``parameters`` was given) at their URDF values. See :meth:`Y_h`.
        """
        return self._kernels("free_position", (self.m,), _vector(q, self.n, "q"))

    def jacobian_dot(self, q: Array, qd: Array, theta: Array, theta_dot: Array) -> Array:
        r"""Time derivative of :math:`\hat J(q, \theta)` along :math:`(\dot q, \dot\theta)`.

        .. math::

            \dot{\hat J} = \sum_i \frac{\partial \hat J}{\partial q_i}\dot q_i
                + \sum_k \frac{\partial \hat J}{\partial \theta_k}\dot\theta_k

        Shape (m, n).
        """
        return self._kernels(
            "jacobian_dot",
            (self.m, self.n),
            _vector(q, self.n, "q"),
            _vector(qd, self.n, "qd"),
            _vector(theta, self.l, "theta"),
            _vector(theta_dot, self.l, "theta_dot"),
        )

    def __repr__(self) -> str:
        return (
            f"KinematicRegressor(tip='{self.tip}', task_axes='{self.task_axes}', n={self.n}, "
            f"l={self.l}, names={list(self.names)}, backend='{self.backend}')"
        )


# ---------------------------------------------------------------------------- helpers
def _candidates(chain: SerialChain, parameters: Sequence[str] | None) -> tuple[str, ...]:
    if parameters is None:
        return chain.nonzero_translation_names()
    if isinstance(parameters, str):
        raise InvalidParameterError("parameters", parameters, "give a list of names, not a string")
    valid = chain.translation_names()
    requested = [str(name) for name in parameters]
    for name in requested:
        if name not in valid:
            raise InvalidParameterError(
                "parameter", name, f"must be a translation of the chain, one of {list(valid)}"
            )
    if len(set(requested)) != len(requested):
        raise InvalidParameterError("parameters", requested, "a name is repeated")
    return tuple(name for name in valid if name in set(requested))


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


def _evaluate_all(
    kernels: codegen.PythonKernels | codegen.CKernels,
    inputs: Mapping[str, Array],
    m: int,
    n: int,
    l: int,  # noqa: E741
) -> dict[str, Array]:
    q, qd, th, thd = inputs["q"], inputs["qd"], inputs["theta"], inputs["theta_dot"]
    return {
        "position": kernels("position", (m,), q, th),
        "jacobian": kernels("jacobian", (m, n), q, th),
        "regressor": kernels("regressor", (m, l), q, qd),
        "free_velocity": kernels("free_velocity", (m,), q, qd),
        "jacobian_dot": kernels("jacobian_dot", (m, n), q, qd, th, thd),
        "position_regressor": kernels("position_regressor", (m, l), q),
        "free_position": kernels("free_position", (m,), q),
    }


def _reproduces(
    kernels: codegen.PythonKernels | codegen.CKernels, payload: Mapping[str, Any]
) -> bool:
    """Whether the kernels reproduce the reference values stored in the payload."""
    try:
        inputs = _reference_inputs(payload)
        m, n, l = int(payload["m"]), int(payload["n"]), len(payload["names"])  # noqa: E741
        outputs = _evaluate_all(kernels, inputs, m, n, l)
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


def _obtain(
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
    built = _build(chain, candidates, nominal)
    kernels, payload = _load_kernels(built, directory, key, backend, fresh=True)
    if kernels is None or payload is None:
        raise symbolic_error("the freshly generated code does not reproduce its own reference")
    if directory is not None:
        _write(directory, key, payload)
    return kernels, payload, False


def _trusted_cache(directory: Path, key: str) -> Path | None:
    """``directory``, or ``None`` when it, entry ``key`` or its library is not the user's alone.

    ``None`` comes with a :class:`~rled_control.errors.CacheWarning` naming the path (the
    module docstring says why the regressor is then generated again).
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


def _build(
    chain: SerialChain, candidates: Sequence[str], nominal: Sequence[float]
) -> dict[str, Any]:
    """Derive, test identifiability, and generate code; the payload of a cache entry."""
    from rled_control.kinematics import identify, symbolic

    started = time.perf_counter()
    derivation = symbolic.derive(chain, candidates)
    symbolic_seconds = time.perf_counter() - started

    started = time.perf_counter()
    result = identify.identify(derivation, chain, candidates)
    kept = result.kept
    dropped_values = {candidates[k]: nominal[k] for k in range(len(candidates)) if k not in kept}
    free_velocity = symbolic.derive_free_velocity(derivation, chain, candidates, dropped_values)
    free_position = symbolic.derive_free_position(derivation, chain, candidates, dropped_values)
    symbols = derivation.symbols
    m, n, total = chain.m, chain.n, len(candidates)
    theta_kept = [symbols.theta[k] for k in kept]
    theta_dot_kept = [symbols.theta_dot[k] for k in kept]
    constants = {symbols.theta[k]: nominal[k] for k in range(total) if k not in kept}
    constants.update({symbols.theta_dot[k]: 0.0 for k in range(total) if k not in kept})
    regressor = [derivation.regressor[r * total + k] for r in range(m) for k in kept]
    position_regressor = [
        derivation.position_regressor[r * total + k] for r in range(m) for k in kept
    ]
    specs = [
        codegen.FunctionSpec(
            "position", {"q": symbols.q, "th": theta_kept}, constants, derivation.position, (m,)
        ),
        codegen.FunctionSpec(
            "jacobian", {"q": symbols.q, "th": theta_kept}, constants, derivation.jacobian, (m, n)
        ),
        codegen.FunctionSpec(
            "regressor", {"q": symbols.q, "qd": symbols.qd}, constants, regressor, (m, len(kept))
        ),
        codegen.FunctionSpec(
            "free_velocity", {"q": symbols.q, "qd": symbols.qd}, constants, free_velocity, (m,)
        ),
        codegen.FunctionSpec(
            "jacobian_dot",
            {"q": symbols.q, "qd": symbols.qd, "th": theta_kept, "thd": theta_dot_kept},
            constants,
            derivation.jacobian_dot,
            (m, n),
        ),
        codegen.FunctionSpec(
            "position_regressor", {"q": symbols.q}, constants, position_regressor, (m, len(kept))
        ),
        codegen.FunctionSpec("free_position", {"q": symbols.q}, constants, free_position, (m,)),
    ]
    python_source = codegen.emit_python(derivation.program, specs)
    c_source_body = codegen.emit_c(derivation.program, specs, "MODULE_NAME")
    module_name = "rled_kinematics_" + codegen.sha256_text(c_source_body)[:24]
    c_source = c_source_body.replace("MODULE_NAME", module_name)
    python_kernels = codegen.PythonKernels(python_source)

    rng = np.random.default_rng(20240607)
    names = [candidates[k] for k in kept]
    theta = np.array([nominal[k] for k in kept]) + 0.05 * rng.standard_normal(len(kept))
    inputs = {
        "q": rng.uniform(-np.pi, np.pi, n),
        "qd": rng.standard_normal(n),
        "theta": theta,
        "theta_dot": rng.standard_normal(len(kept)),
    }
    outputs = _evaluate_all(python_kernels, inputs, m, n, len(kept))
    velocity = outputs["jacobian"] @ inputs["qd"]
    affine = outputs["regressor"] @ inputs["theta"] + outputs["free_velocity"]
    if not np.allclose(velocity, affine, rtol=1e-9, atol=1e-9):
        raise symbolic.DerivationError(
            f"J q̇ = {velocity} but Y θ + Y0 = {affine} on the self-test sample"
        )
    position_affine = outputs["position_regressor"] @ inputs["theta"] + outputs["free_position"]
    if not np.allclose(outputs["position"], position_affine, rtol=1e-9, atol=1e-9):
        raise symbolic.DerivationError(
            f"h = {outputs['position']} but Y_h θ + h0 = {position_affine} on the self-test sample"
        )
    codegen_seconds = time.perf_counter() - started
    return {
        "names": names,
        "candidates": list(candidates),
        "theta_nominal": [nominal[k] for k in kept],
        "dropped": [candidates[k] for k in range(total) if k not in kept],
        "merged": [list(group) for group in result.merged],
        "rank": result.rank,
        "joint_names": list(chain.joint_names),
        "task_axes": chain.task_axes,
        "tip": chain.tip,
        "n": n,
        "m": m,
        "assignments": len(derivation.program.assignments),
        "python_source": python_source,
        "c_source": c_source,
        "c_module": module_name,
        "library_sha256": None,
        "reference": {
            **{k: v.tolist() for k, v in inputs.items()},
            "outputs": {k: v.ravel().tolist() for k, v in outputs.items()},
        },
        "timings": {"symbolic": symbolic_seconds, "codegen": codegen_seconds, "compile": 0.0},
    }
