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
code (:mod:`rled_control.kinematics.build`) and cached on disk
(:mod:`rled_control.kinematics.cache`, :mod:`rled_control.kinematics.codegen`).

The cache holds code that runs here, so it is used only when the folder, the entry and its
compiled library are the user's alone (:mod:`rled_control.support.cache_trust`). Otherwise the
regressor is generated again without the cache, as with ``cache_dir=False``, and a
:class:`~rled_control.errors.CacheWarning` names the path: the run goes on (the regressor
has no other path to fall back to, and generating it again takes seconds), and nothing is
read from, run from or written to the untrusted cache.

A :class:`KinematicRegressor` keeps only the chain it parsed and the generated code: no
reference to the :class:`~rled_control.arm.model.ArmModel` nor to any Pinocchio object, so a
controller that holds one cannot read the true kinematics or dynamics.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rled_control.arm.urdf import UrdfDescription, parse_urdf, read_urdf_file
from rled_control.errors import InvalidParameterError
from rled_control.kinematics import codegen
from rled_control.kinematics.cache import obtain_kernels, symbolic_error, trusted_cache
from rled_control.kinematics.chain import SerialChain, chain_of_description

__all__ = ["BACKENDS", "ArmLike", "BuildInfo", "KinematicRegressor", "symbolic_error"]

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
            directory = trusted_cache(directory, key)

        nominal = [chain.translation_value(name) for name in candidates]
        kernels, payload, from_cache = obtain_kernels(
            chain, candidates, nominal, directory, key, backend
        )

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
