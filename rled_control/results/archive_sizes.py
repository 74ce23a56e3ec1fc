r"""The sizes of a result archive's members, checked before any member is inflated.

A ``result.npz`` is a zip of ``.npy`` members, and a deflated member of zeros shrinks about a
thousandfold: a 4 MB file can hold a member that inflates to 4 GiB. Reading one as numpy does
allocates its header's shape first and then inflates into it, so such a file ends in a
``MemoryError`` after minutes. :meth:`SimulationResult.load
<rled_control.results.result.SimulationResult.load>` therefore checks every member before it reads
one, from the zip directory and each member's ``.npy`` header (a few hundred bytes inflated):

1. **Consistency** (:func:`read_member_headers`): a member's inflated size in the zip
   directory equals its ``.npy`` header's length plus shape × item size, as numpy writes
   it; anything else is a damaged or crafted archive.
2. **Text** members (the record, the metadata, the markers: numpy ``U``/``S`` arrays) are at
   most :data:`MAX_TEXT_BYTES` (64 MiB) each, before the record is parsed. A run record is a
   few kB (the scenario's YAML included), metadata the caller's notes.
3. **Numbers** (:func:`check_member_bounds`), once the record is read: no run records more
   than :math:`N_{max}` samples, :math:`N_{max}` = the output samples of its horizon at the
   faster of its output and control rates, plus the recorder's spare row
   (:func:`~rled_control.results.record_size.output_sample_count`; a camera's frames are no faster
   than the control rate); and no sample more than :math:`r = 1 + 5n + m + e` values (the
   time, q, q̇, I, I_d, u, X, the estimates; :mod:`rled_control.results.record_size`). So a numeric
   member holds at most :math:`N_{max} r` values, and all of them together at most
   :math:`2 N_{max} r` (the series and estimates are :math:`r + m` per sample with e, the
   camera's frames :math:`2 + m`, and :math:`2m + 2 \le r`) plus 1 MiB for the rest (the
   controller's final state, the flags). The archive must also fit in the memory available
   (:func:`~rled_control.results.record_size.available_memory`).

Members whose header declares Python objects are not sized here: the loader refuses them
unread (``allow_pickle=False``).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from rled_control.errors import RLEDControlError
from rled_control.results.record import RunRecord
from rled_control.results.record_size import available_memory, output_sample_count

__all__ = [
    "MAX_TEXT_BYTES",
    "ArchiveMemberError",
    "MemberHeader",
    "check_member_bounds",
    "read_member_headers",
]

#: the largest text member (record, metadata, markers) [bytes]
MAX_TEXT_BYTES = 64 * 2**20
#: allowance for the numeric members that do not grow with the samples [bytes]
FIXED_NUMERIC_BYTES = 2**20


class ArchiveMemberError(RLEDControlError, ValueError):
    """A member of a result archive is inconsistent with its header, or larger than allowed.

    Attributes:
        member: the member's name in the zip (``q.npy``).
        reason: what is wrong, with the sizes.
    """

    def __init__(self, member: str, reason: str) -> None:
        self.member = member
        self.reason = reason
        super().__init__(f"member '{member}': {reason}")


class MemberHeader(NamedTuple):
    """A member's ``.npy`` header and sizes.

    Attributes:
        name: the field's name (the member's without ``.npy``).
        shape: the array's shape.
        dtype: its dtype.
        data_bytes: shape × item size [bytes].
        inflated_bytes: the member's size once inflated, from the zip directory [bytes].
        stored_bytes: its compressed size in the file [bytes].
    """

    name: str
    shape: tuple[int, ...]
    dtype: np.dtype
    data_bytes: int
    inflated_bytes: int
    stored_bytes: int


def _header(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo
) -> tuple[tuple[int, ...], np.dtype, int]:
    """(shape, dtype, header length) of a ``.npy`` member, inflating only its header."""
    with archive.open(info) as stream:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
        else:  # pragma: no cover (read_magic refuses other versions)
            raise ValueError(f"unknown .npy version {version}")
        return tuple(int(size) for size in shape), dtype, stream.tell()


def read_member_headers(archive: zipfile.ZipFile) -> dict[str, MemberHeader]:
    """Every member's header, after the consistency and text checks (module docstring).

    Raises:
        ArchiveMemberError: a member that is not an ``.npy``, whose header is unreadable,
            whose inflated size disagrees with its header, or a text member over
            :data:`MAX_TEXT_BYTES`.
    """
    headers: dict[str, MemberHeader] = {}
    for info in archive.infolist():
        try:
            shape, dtype, header_bytes = _header(archive, info)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
            raise ArchiveMemberError(
                info.filename, f"not a readable .npy array ({error})"
            ) from None
        name = info.filename[: -len(".npy")] if info.filename.endswith(".npy") else info.filename
        if dtype.hasobject:  # refused unread by the loader (allow_pickle=False)
            headers[name] = MemberHeader(name, shape, dtype, 0, info.file_size, info.compress_size)
            continue
        data_bytes = math.prod(shape) * dtype.itemsize
        if info.file_size != header_bytes + data_bytes:
            raise ArchiveMemberError(
                info.filename,
                f"its header declares {dtype} values of shape {shape} ({data_bytes:,} bytes "
                f"after a {header_bytes}-byte header), but it inflates to {info.file_size:,} "
                f"bytes ({info.compress_size:,} stored); the archive is damaged or crafted "
                "and was not loaded",
            )
        if dtype.kind in "US" and data_bytes > MAX_TEXT_BYTES:
            raise ArchiveMemberError(
                info.filename,
                f"a text field of {data_bytes:,} bytes ({info.compress_size:,} stored); "
                f"a result's text fields are at most {MAX_TEXT_BYTES:,} bytes; not loaded",
            )
        headers[name] = MemberHeader(
            name, shape, dtype, data_bytes, info.file_size, info.compress_size
        )
    return headers


def check_member_bounds(headers: Mapping[str, MemberHeader], record: RunRecord) -> None:
    """Check the numeric members against the bounds the run record gives (module docstring).

    Raises:
        ArchiveMemberError: a member, or all of them together, larger than the run could
            have recorded, or than the memory available.
    """
    settings = record.simulation
    rate = max(float(settings.output_rate), float(settings.sample_rate))
    samples = output_sample_count(float(record.horizon), rate) + 1
    joints, axes = len(record.arm.joint_names), len(record.arm.task_axes)
    estimates = sum(int(info.size) for info in record.controller.estimates)
    per_sample = 1 + 5 * joints + axes + estimates
    member_values = samples * per_sample
    where = (
        f"the run record allows at most {samples:,} samples (horizon {record.horizon:g} s at "
        f"{rate:g} Hz) of {per_sample} values"
    )
    total = 0
    for header in headers.values():
        if header.dtype.kind in "USO":
            continue
        values = math.prod(header.shape)
        if values > member_values:
            raise ArchiveMemberError(
                f"{header.name}.npy",
                f"it declares shape {header.shape} ({values:,} values, {header.data_bytes:,} "
                f"bytes inflated from {header.stored_bytes:,}), but {where}, at most "
                f"{member_values:,} values in one field; not loaded",
            )
        total += header.data_bytes
    largest = 2 * member_values * 8 + FIXED_NUMERIC_BYTES
    if total > largest:
        biggest = max(headers.values(), key=lambda header: header.data_bytes)
        raise ArchiveMemberError(
            f"{biggest.name}.npy",
            f"the numeric fields declare {total:,} bytes together, but {where}, at most "
            f"{largest:,} bytes in all; not loaded",
        )
    memory = available_memory()
    if memory is not None and total > memory.bytes:
        biggest = max(headers.values(), key=lambda header: header.data_bytes)
        raise ArchiveMemberError(
            f"{biggest.name}.npy",
            f"the numeric fields declare {total:,} bytes together, more than the "
            f"{memory.bytes:,} bytes of memory available ({memory.source}); not loaded",
        )
