"""A :class:`~rled_control.results.result.SimulationResult` as a file: the ``.npz`` format.

:func:`save_result` writes a result's arrays, its run record and metadata (as JSON text) and
its format marker into a compressed ``.npz``, through a temporary file renamed onto the
target; :func:`load_result` reads one back, refusing pickled objects and checking every
member's size against its header and against what the run record says the run could have
recorded (:mod:`rled_control.results.archive_sizes`) before it is inflated.
:meth:`SimulationResult.save <rled_control.results.result.SimulationResult.save>` and
:meth:`SimulationResult.load <rled_control.results.result.SimulationResult.load>` delegate
here; :class:`ResultFileError` and :class:`ResultNotFoundError` are also importable from
:mod:`rled_control.results.result`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import InvalidParameterError, RLEDControlError
from rled_control.plant.camera import CameraFrames
from rled_control.results.archive_sizes import (
    ArchiveMemberError,
    MemberHeader,
    check_member_bounds,
    read_member_headers,
)
from rled_control.results.divergence import Divergence
from rled_control.results.record import RunRecord

if TYPE_CHECKING:
    from rled_control.results.result import SimulationResult

__all__ = [
    "SERIES",
    "ResultFileError",
    "ResultNotFoundError",
    "load_result",
    "save_result",
    "to_jsonable",
]

#: the time-series fields of a result, in order, (N,) for t and (N, ·) for the others
SERIES = ("t", "q", "qd", "I", "I_d", "u", "X", "e")
_SERIES = SERIES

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


def save_result(result: SimulationResult, path: str | Path) -> Path:
    """Write ``result`` to a compressed ``.npz`` (the record as a JSON string inside).

    The archive is written to a temporary file beside ``path`` and renamed onto it, so
    an interrupted save never leaves a truncated file.

    Args:
        result: the result to write.
        path: file name; ``.npz`` is appended when missing.

    Returns:
        The path written.
    """
    target = Path(path)
    if target.suffix != ".npz":
        target = target.with_name(target.name + ".npz")
    target.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, Any] = {name: getattr(result, name) for name in _SERIES}
    for name, values in result.estimates.items():
        arrays[_ESTIMATE_PREFIX + name] = values
    arrays["format"] = np.array(_FORMAT)
    arrays["record"] = np.array(json.dumps(result.record.to_json()))
    arrays["metadata"] = np.array(json.dumps(result.metadata, default=_json_default))
    arrays["truncated"] = np.array(result.truncated)
    arrays["wall_time"] = np.array(np.nan if result.wall_time is None else result.wall_time)
    divergence = None if result.divergence is None else vars(result.divergence)
    arrays["divergence"] = np.array(json.dumps(divergence))
    if result.final_controller_state is not None:
        arrays["final_controller_state"] = result.final_controller_state
    if result.camera_frames is not None:
        for name, values in result.camera_frames.to_arrays().items():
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


def load_result(cls: type[SimulationResult], path: str | Path) -> SimulationResult:
    """Read a result written by :func:`save_result`, as a ``cls``.

    Only plain numeric and text arrays are read: a file holding pickled Python objects
    is refused, never unpickled. Every member's size is checked before it is inflated
    (:mod:`rled_control.results.archive_sizes`): against its own header, and against what the
    run record says the run could have recorded, so a "zip bomb" is refused unread.

    Args:
        cls: :class:`~rled_control.results.result.SimulationResult` (or a subclass).
        path: the file.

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
