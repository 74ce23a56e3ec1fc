"""The record of one closed-loop simulation: time series, estimates, run record, summary, I/O.

A :class:`SimulationResult` is immutable (its arrays are read-only). It stores what a plot,
a replay or a regression check needs: the plant's true state (q, q̇, I) and task position,
the controller's desired current and voltage, the controller's adaptive estimates (whatever
the controller describes in its :attr:`~rled_control.controllers.base.Controller.estimate_info`),
and the typed :class:`~rled_control.results.record.RunRecord` of what was run (arm, motors, damping,
controller and its settings, solver settings, target, q(0), horizon, the scenario YAML when
there is one).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from rled_control.controllers.base import EstimateInfo
from rled_control.errors import InvalidParameterError, RLEDControlError
from rled_control.plant.camera import CameraFrames
from rled_control.results.archive_sizes import (
    ArchiveMemberError,
    MemberHeader,
    check_member_bounds,
    read_member_headers,
)
from rled_control.results.record import RunRecord

__all__ = ["Divergence", "ResultFileError", "ResultNotFoundError", "SimulationResult"]

#: the time-series fields, (N,) for t and (N, ·) for the others
_SERIES = ("t", "q", "qd", "I", "I_d", "u", "X", "e")

#: the time-series fields of a result, in order (public name)
SERIES = _SERIES

#: format marker written into every file
_FORMAT = "rled-control-result/2"
#: the markers of older formats this version recognises but does not read
_OLD_FORMATS = ("rled-control-result/1",)
#: prefix of an estimate's array in the file
_ESTIMATE_PREFIX = "estimate."
#: prefix of the camera frames' arrays in the file
_CAMERA_PREFIX = "camera."


class ResultFileError(RLEDControlError, ValueError):
    """A file is not a saved :class:`SimulationResult` (or misses a field)."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"'{path}' is not a rled-control result file: {reason}")


class ResultNotFoundError(RLEDControlError, FileNotFoundError):
    """The result file does not exist."""

    def __init__(self, path: str) -> None:
        self.path = path
        super().__init__(f"result file not found: '{path}'")


def _array(archive: Any, name: str, source: str) -> np.ndarray:
    """One field of the archive, refusing pickled objects (``allow_pickle=False``)."""
    if name not in archive.files:
        raise ResultFileError(source, f"missing field '{name}'")
    try:
        return np.asarray(archive[name])
    except ValueError as error:
        if "pickle" in str(error) or "Object arrays" in str(error):
            raise ResultFileError(
                source,
                f"field '{name}' holds pickled Python objects, which a result file never "
                "does; it was not loaded",
            ) from None
        raise ResultFileError(source, f"field '{name}' cannot be read ({error})") from None


def _numbers(archive: Any, name: str, source: str) -> np.ndarray:
    """A numeric (or boolean) field of the archive."""
    array = _array(archive, name, source)
    if not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise ResultFileError(source, f"field '{name}' holds {array.dtype} values, not numbers")
    return array


def _json_field(archive: Any, name: str, source: str, kinds: tuple[type, ...]) -> Any:
    """A JSON-text field of the archive whose value is one of ``kinds``."""
    array = _array(archive, name, source)
    if array.dtype.kind not in "US":
        raise ResultFileError(source, f"field '{name}' holds {array.dtype} values, not text")
    try:
        value = json.loads(str(array))
    except ValueError:
        raise ResultFileError(source, f"field '{name}' is not JSON text") from None
    if not isinstance(value, kinds):
        expected = " or ".join("null" if kind is type(None) else kind.__name__ for kind in kinds)
        raise ResultFileError(
            source, f"field '{name}' holds a JSON {type(value).__name__}, not a {expected}"
        )
    return value


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise TypeError(f"metadata value {value!r} of type {type(value).__name__} is not JSON-able")


def to_jsonable(value: Any) -> Any:
    """Round-trip ``value`` through JSON (numpy arrays and Paths become lists and strings)."""
    return json.loads(json.dumps(value, default=_json_default))


#: the kinds of early stop a :class:`Divergence` reason can begin with (else ``"diverged"``)
STOP_KINDS = ("stalled", "interrupted")


@dataclass(frozen=True)
class Divergence:
    """Where and why a run stopped early.

    A divergence (:class:`~rled_control.errors.SimulationDivergedError`), a stalled solver
    (:class:`~rled_control.errors.SimulationStalledError`, reason ``"stalled: ..."``) or an
    interrupt (:class:`~rled_control.errors.SimulationInterruptedError`, reason
    ``"interrupted ..."``); :attr:`kind` says which.

    Attributes:
        time: simulated time of the detection (of an interrupt: the time the run had
            reached). [s]
        reason: what was detected (non-finite state, a bound exceeded, a solver failure, a
            stall, an interrupt).
    """

    time: float
    reason: str

    @property
    def kind(self) -> str:
        """``"stalled"``, ``"interrupted"`` (the reason's first word) or ``"diverged"``."""
        for kind in STOP_KINDS:
            if self.reason.startswith(kind):
                return kind
        return "diverged"


def _read_fields(
    archive: Any, source: str, headers: Mapping[str, MemberHeader] | None = None
) -> dict[str, Any]:
    """The constructor arguments of a result from an open ``.npz`` archive.

    With ``headers`` (:func:`~rled_control.results.archive_sizes.read_member_headers`), the numeric
    fields are checked against the bounds the run record gives before any is read.
    """
    marker = str(_array(archive, "format", source)) if "format" in archive.files else None
    if marker in _OLD_FORMATS:
        raise ResultFileError(
            source,
            f"it has the older format '{marker}' (metadata by string keys, six fixed "
            f"SP-ID estimates), which this version does not read ('{_FORMAT}'); run "
            "the scenario.yaml saved beside it again to rewrite it",
        )
    if marker != _FORMAT:
        raise ResultFileError(source, f"missing format marker '{_FORMAT}'")
    required = (*_SERIES, "record", "metadata", "truncated", "wall_time", "divergence")
    missing = [name for name in required if name not in archive.files]
    if missing:
        raise ResultFileError(source, f"missing fields {missing}")
    try:
        record = RunRecord.from_json(_json_field(archive, "record", source, (dict,)))
    except (KeyError, TypeError, ValueError, RLEDControlError) as exc:
        if isinstance(exc, ResultFileError):
            raise
        raise ResultFileError(source, f"unreadable run record ({exc})") from None
    if headers is not None:
        try:
            check_member_bounds(headers, record)
        except ArchiveMemberError as error:
            raise ResultFileError(source, str(error)) from None
    names = [info.name for info in record.controller.estimates]
    absent = [name for name in names if _ESTIMATE_PREFIX + name not in archive.files]
    if absent:
        raise ResultFileError(source, f"missing estimates {absent}")
    values: dict[str, Any] = {name: _numbers(archive, name, source) for name in _SERIES}
    values["estimates"] = {
        name: _numbers(archive, _ESTIMATE_PREFIX + name, source) for name in names
    }
    values["record"] = record
    values["metadata"] = _json_field(archive, "metadata", source, (dict,))
    values["truncated"] = bool(_numbers(archive, "truncated", source))
    wall_time = float(_numbers(archive, "wall_time", source))
    values["wall_time"] = None if math.isnan(wall_time) else wall_time
    divergence = _json_field(archive, "divergence", source, (dict, type(None)))
    try:
        values["divergence"] = (
            None
            if divergence is None
            else Divergence(time=float(divergence["time"]), reason=str(divergence["reason"]))
        )
    except (KeyError, TypeError, ValueError):
        raise ResultFileError(
            source, f"field 'divergence' is not {{time, reason}}: {divergence!r}"
        ) from None
    if "final_controller_state" in archive.files:
        values["final_controller_state"] = _numbers(archive, "final_controller_state", source)
    camera = {
        name[len(_CAMERA_PREFIX) :]: _numbers(archive, name, source)
        for name in archive.files
        if name.startswith(_CAMERA_PREFIX)
    }
    if camera:
        try:
            values["camera_frames"] = CameraFrames.from_arrays(camera)
        except (KeyError, TypeError, ValueError, RLEDControlError) as exc:
            raise ResultFileError(source, f"unreadable camera frames ({exc})") from None
    return values


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of a closed-loop run (N output samples).

    An estimate's series is also an attribute of its name: ``result.theta_K`` is
    ``result.estimates["theta_K"]``.

    Attributes:
        t: output times (N,). [s]
        q: joint positions (N, n). [rad] or [m]
        qd: joint velocities (N, n). [rad/s] or [m/s]
        I: armature currents (N, n). [A]
        I_d: desired currents (N, n). [A]
        u: applied armature voltages (after any voltage limit) (N, n). [V]
        X: true task position (N, m). [m]
        e: true task error X − X_d (N, m). [m]
        estimates: each recorded estimate's series (N, size), by its name (the names and
            units are in ``record.controller.estimates``).
        record: what was run (:class:`~rled_control.results.record.RunRecord`).
        metadata: the caller's own JSON-able notes (``run_closed_loop(metadata=...)``).
        truncated: True for a partial record (the run diverged, stalled or was
            interrupted; see :attr:`divergence`).
        wall_time: wall-clock duration of the run. [s]
        divergence: where and why a truncated run stopped, or ``None``.
        final_controller_state: the controller state at the last sample (state_size,), from
            which a run continues this one
            (``run_closed_loop(..., controller_state0=...)``); ``None`` for an empty record.
        camera_frames: the frames the camera exposed (``settings.camera``), or ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    I: np.ndarray  # noqa: E741 (paper symbol)
    I_d: np.ndarray
    u: np.ndarray
    X: np.ndarray
    e: np.ndarray
    estimates: Mapping[str, np.ndarray]
    record: RunRecord
    metadata: dict[str, Any] = field(default_factory=dict)
    truncated: bool = False
    wall_time: float | None = None
    divergence: Divergence | None = None
    final_controller_state: np.ndarray | None = None
    camera_frames: CameraFrames | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1:
            raise InvalidParameterError("t", self.t, "must be 1-D")
        count = t.shape[0]

        def series(name: str, value: Any, columns: int | None = None) -> np.ndarray:
            array = np.array(value, dtype=float)
            if name != "t" and (array.ndim != 2 or array.shape[0] != count):
                raise InvalidParameterError(
                    name, array.shape, f"must be 2-D with {count} rows (one per output time)"
                )
            if columns is not None and array.shape[1] != columns:
                raise InvalidParameterError(
                    name, array.shape, f"must have {columns} columns (the estimate's size)"
                )
            array.setflags(write=False)
            return array

        for name in _SERIES:
            object.__setattr__(self, name, series(name, getattr(self, name)))
        infos = self.record.controller.estimates
        names = [info.name for info in infos]
        if sorted(self.estimates) != sorted(names):
            raise InvalidParameterError(
                "estimates",
                sorted(self.estimates),
                f"must be the controller's estimates {names} (record.controller.estimates)",
            )
        estimates = {
            info.name: series(info.name, self.estimates[info.name], info.size) for info in infos
        }
        object.__setattr__(self, "estimates", MappingProxyType(estimates))
        object.__setattr__(self, "metadata", to_jsonable(dict(self.metadata)))
        object.__setattr__(self, "truncated", bool(self.truncated))
        if self.wall_time is not None:
            object.__setattr__(self, "wall_time", float(self.wall_time))
        if self.final_controller_state is not None:
            state = np.array(self.final_controller_state, dtype=float)
            if state.ndim != 1:
                raise InvalidParameterError(
                    "final_controller_state", state.shape, "must be 1-D (state_size,)"
                )
            state.setflags(write=False)
            object.__setattr__(self, "final_controller_state", state)
        if self.camera_frames is not None and not isinstance(self.camera_frames, CameraFrames):
            raise InvalidParameterError(
                "camera_frames",
                self.camera_frames,
                "must be a rled_control.plant.camera.CameraFrames",
            )

    def __getattr__(self, name: str) -> np.ndarray:
        """An estimate's series by its name (``result.theta_J``)."""
        estimates = self.__dict__.get("estimates")
        if estimates is not None and name in estimates:
            return estimates[name]
        known = [] if estimates is None else sorted(estimates)
        raise AttributeError(
            f"{type(self).__name__!r} has no attribute {name!r} (this run's estimates: {known})"
        )

    # ------------------------------------------------------------------------------ derived

    @property
    def X_d(self) -> np.ndarray:  # noqa: N802 (paper symbol)
        """The target (m,) [m]."""
        return np.array(self.record.target)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints (n,)."""
        return self.record.arm.joint_names

    @property
    def task_axes(self) -> str:
        """The task axes, e.g. ``"xy"``."""
        return self.record.arm.task_axes

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the kinematic parameters θ_J the estimates refer to (empty: none)."""
        return self.record.controller.parameter_names

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """The descriptions of :attr:`estimates` (names, symbols, units, bounds, ...)."""
        return self.record.controller.estimates

    @property
    def interrupted(self) -> bool:
        """Whether the run was stopped by an interrupt (:attr:`Divergence.kind`)."""
        return self.divergence is not None and self.divergence.kind == "interrupted"

    @property
    def current_error(self) -> np.ndarray:
        """The current tracking error Ĩ = I − I_d (N, n) [A]."""
        return self.I - self.I_d

    @property
    def error_norm(self) -> np.ndarray:
        """The error norm ‖e(t)‖ (N,) [m]."""
        with np.errstate(over="ignore", invalid="ignore"):
            return np.linalg.norm(self.e, axis=1)

    def settling_time(self, tolerance: float = 1e-3) -> float | None:
        """The first time after which ‖e‖ stays within ``tolerance`` [m] to the end.

        Returns:
            That time [s], or None if ‖e‖ exceeds the tolerance at the last sample.
        """
        outside = np.flatnonzero(self.error_norm > tolerance)
        if outside.size == 0:
            return float(self.t[0]) if self.t.size else None
        last = int(outside[-1])
        if last == self.t.size - 1:
            return None
        return float(self.t[last + 1])

    def in_bounds(self, name: str, tolerance: float = 1e-9) -> bool | None:
        """Whether estimate ``name`` stayed within the bounds its law keeps it in.

        Returns:
            None for an estimate the law does not bound (or an empty record).

        Raises:
            KeyError: no estimate of that name.
        """
        info = self.record.controller.estimate(name)
        values = self.estimates[name]
        if not info.bounded or values.size == 0:
            return None
        lo = np.full(info.size, -np.inf) if info.lower is None else np.array(info.lower)
        hi = np.full(info.size, np.inf) if info.upper is None else np.array(info.upper)
        width = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        slack = tolerance * np.maximum(1.0, np.abs(width))
        return bool(np.all(values >= lo - slack) and np.all(values <= hi + slack))

    def summary(self, tolerance: float = 1e-3, *, collisions: bool = False) -> dict[str, Any]:
        """Key figures of the run (JSON-able). Deprecated: use :func:`rled_control.summarize`.

        ``summarize(result, tolerance, collisions=collisions).to_dict()``
        (:func:`rled_control.results.summary.summarize`) gives the same keys and more, as a
        typed :class:`~rled_control.results.summary.RunSummary` first.
        """
        import warnings

        from rled_control.results.summary import summarize

        warnings.warn(
            "SimulationResult.summary() is deprecated: use rled_control.summarize(result)"
            " (rled_control.results.summary), and .to_dict() for the JSON form",
            DeprecationWarning,
            stacklevel=2,
        )
        return summarize(self, tolerance, collisions=collisions).to_dict()

    def joint_limit_violations(self) -> dict[str, float]:
        """Joints that left their URDF limits during the run, with the largest excursion.

        Returns:
            ``{joint name: largest distance beyond its limit}`` [rad or m], empty when every
            joint stayed inside (or the record is empty).
        """
        if self.t.size == 0:
            return {}
        low = np.array(self.record.arm.lower_limits, dtype=float)
        high = np.array(self.record.arm.upper_limits, dtype=float)
        excess = np.maximum(np.max(low - self.q, axis=0), np.max(self.q - high, axis=0))
        return {
            name: float(value)
            for name, value in zip(self.joint_names, excess, strict=True)
            if value > 0.0
        }

    # ---------------------------------------------------------------------------------- I/O

    def save(self, path: str | Path) -> Path:
        """Write the result to a compressed ``.npz`` (the record as a JSON string inside).

        The archive is written to a temporary file beside ``path`` and renamed onto it, so
        an interrupted save never leaves a truncated file.

        Args:
            path: file name; ``.npz`` is appended when missing.

        Returns:
            The path written.
        """
        target = Path(path)
        if target.suffix != ".npz":
            target = target.with_name(target.name + ".npz")
        target.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {name: getattr(self, name) for name in _SERIES}
        for name, values in self.estimates.items():
            arrays[_ESTIMATE_PREFIX + name] = values
        arrays["format"] = np.array(_FORMAT)
        arrays["record"] = np.array(json.dumps(self.record.to_json()))
        arrays["metadata"] = np.array(json.dumps(self.metadata, default=_json_default))
        arrays["truncated"] = np.array(self.truncated)
        arrays["wall_time"] = np.array(np.nan if self.wall_time is None else self.wall_time)
        divergence = None if self.divergence is None else vars(self.divergence)
        arrays["divergence"] = np.array(json.dumps(divergence))
        if self.final_controller_state is not None:
            arrays["final_controller_state"] = self.final_controller_state
        if self.camera_frames is not None:
            for name, values in self.camera_frames.to_arrays().items():
                arrays[_CAMERA_PREFIX + name] = values
        # write a temporary file beside the target and rename it: an interrupted save leaves
        # the previous file (or none), never a truncated archive
        handle, temporary = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=".partial", dir=target.parent
        )
        try:
            with os.fdopen(handle, "wb") as stream:
                np.savez_compressed(stream, **arrays)
            os.replace(temporary, target)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise
        return target

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        Only plain numeric and text arrays are read: a file holding pickled Python objects
        is refused, never unpickled. Every member's size is checked before it is inflated
        (:mod:`rled_control.results.archive_sizes`): against its own header, and against what the
        run record says the run could have recorded, so a "zip bomb" is refused unread.

        Raises:
            ResultNotFoundError: no such file (a ``FileNotFoundError``).
            ResultFileError: the path is a folder, or the file is not a result file (not an
                ``.npz`` archive, cut short, pickled objects, no format marker, a missing,
                unreadable or inconsistent field, a member larger than its header or than
                its run could have recorded), or it is of an older format (the message
                says how to rewrite it).
        """
        source = Path(path)
        name = str(source)
        if source.is_dir():
            raise ResultFileError(name, "it is a folder")
        if not source.exists():
            raise ResultNotFoundError(name)
        with source.open("rb"):  # an unreadable file is an OSError (PermissionError), not "no zip"
            pass
        if not zipfile.is_zipfile(source):
            raise ResultFileError(
                name,
                "it is not an .npz (zip) archive, or it is cut short; result files are "
                "written by `rled-control run` or SimulationResult.save",
            )
        try:
            with np.load(source, allow_pickle=False) as archive:
                try:
                    headers = read_member_headers(archive.zip)
                except ArchiveMemberError as error:
                    raise ResultFileError(name, str(error)) from None
                values = _read_fields(archive, name, headers)
        except (OSError, EOFError, zipfile.BadZipFile) as error:
            raise ResultFileError(name, f"the archive is damaged ({error})") from None
        try:
            return cls(**values)
        except (InvalidParameterError, TypeError, ValueError) as error:
            raise ResultFileError(name, f"inconsistent fields: {error}") from None

    def __repr__(self) -> str:
        span = f"t = [{self.t[0]:.4g}, {self.t[-1]:.4g}] s" if self.t.size else "empty"
        return (
            f"SimulationResult({self.t.size} samples, {span}, n={self.q.shape[1]}, "
            f"task_axes={self.task_axes!r}, controller={self.record.controller.type!r}, "
            f"truncated={self.truncated})"
        )
