"""Result archives whose members inflate far beyond their run (rled_control.results.archive_sizes).

Each test writes a REAL crafted ``.npz`` with :mod:`zipfile`: the members of a genuine saved
result, with one replaced by a deflated member of zeros (128 MiB of zeros deflate to about
130 kB). ``SimulationResult.load`` must refuse it with a ResultFileError naming the file and
the member, before inflating it: the peak of Python's allocations (numpy's arrays are traced
by :mod:`tracemalloc`) during the load stays far below the member's size.
"""

from __future__ import annotations

import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from rled_control.results.archive_sizes import MAX_TEXT_BYTES
from rled_control.results.result import ResultFileError, SimulationResult
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper

MEMBER_BYTES = 128 * 2**20  # the crafted member's inflated data [bytes]
CHUNK = bytes(2**20)


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A genuine 0.2 s result of the paper's case 1, saved."""
    result = run_closed_loop(
        paper.plant(), paper.controller(1), paper.initial_joints(), 0.2, progress=False
    )
    return result.save(tmp_path_factory.mktemp("good") / "good.npz")


def crafted(
    good: Path, target: Path, member: str, shape: tuple[int, ...], dtype: str, data_bytes: int
) -> Path:
    """``good`` with ``member`` replaced: a header of ``shape``/``dtype``, then zeros.

    The zeros are ``data_bytes`` long, streamed into a deflated member in 1 MiB chunks (the
    test never holds them).
    """
    with (
        zipfile.ZipFile(good) as source,
        zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as out,
    ):
        for info in source.infolist():
            if info.filename != member:
                out.writestr(info.filename, source.read(info))
        with out.open(member, "w", force_zip64=True) as stream:
            header = {
                "descr": np.lib.format.dtype_to_descr(np.dtype(dtype)),
                "fortran_order": False,
                "shape": shape,
            }
            np.lib.format.write_array_header_1_0(stream, header)
            remaining = data_bytes
            while remaining > 0:
                stream.write(CHUNK[: min(len(CHUNK), remaining)])
                remaining -= len(CHUNK)
    return target


def load_traced(path: Path) -> tuple[BaseException | None, int, float]:
    """(the error of loading ``path`` or None, peak traced allocation [bytes], seconds)."""
    tracemalloc.start()
    started = time.perf_counter()
    error: BaseException | None = None
    try:
        SimulationResult.load(path)
    except Exception as caught:  # noqa: BLE001 (the test inspects it)
        error = caught
    seconds = time.perf_counter() - started
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return error, peak, seconds


def test_a_member_whose_shape_is_huge_is_refused_before_it_is_inflated(
    good: Path, tmp_path: Path
) -> None:
    """q.npy declares (8.4 M, 2) float64 (128 MiB) in a 0.2 s run's file: refused unread.

    Its header and its size agree, so only the bound from the run record (≈ 0.2 s × 1 kHz
    samples of r values) refuses it; the load's peak allocation stays below 20 MB, and the
    error names the file, the member and the bound.
    """
    rows = MEMBER_BYTES // 16
    bomb = crafted(good, tmp_path / "bomb.npz", "q.npy", (rows, 2), "<f8", rows * 16)
    assert bomb.stat().st_size < 2_000_000
    error, peak, seconds = load_traced(bomb)
    assert isinstance(error, ResultFileError), error
    message = str(error)
    assert message.startswith(f"'{bomb}' is not a rled-control result file: member 'q.npy'")
    assert "the run record allows at most 202 samples" in message
    assert peak < 20_000_000, f"{peak:,} bytes allocated while refusing"
    assert seconds < 5.0


def test_a_member_that_inflates_beyond_its_header_is_refused(good: Path, tmp_path: Path) -> None:
    """q.npy's header says the run's own shape, its data inflates to 128 MiB: refused unread.

    The zip directory's inflated size disagrees with header + shape × item size.
    """
    with np.load(good) as archive:
        shape = archive["q"].shape
    bomb = crafted(good, tmp_path / "mismatch.npz", "q.npy", shape, "<f8", MEMBER_BYTES)
    error, peak, _ = load_traced(bomb)
    assert isinstance(error, ResultFileError), error
    assert "member 'q.npy': its header declares float64 values of shape" in str(error)
    assert f"inflates to {MEMBER_BYTES + 128:,} bytes" in str(error)
    assert peak < 20_000_000


def test_a_text_member_over_the_text_bound_is_refused_before_the_record_is_read(
    good: Path, tmp_path: Path
) -> None:
    """The record member declared as 80 MiB of text is refused before it is parsed."""
    characters = (MAX_TEXT_BYTES + 16 * 2**20) // 4
    bomb = crafted(good, tmp_path / "text.npz", "record.npy", (), f"<U{characters}", characters * 4)
    error, peak, _ = load_traced(bomb)
    assert isinstance(error, ResultFileError), error
    assert "member 'record.npy': a text field of 83,886,080 bytes" in str(error)
    assert peak < 20_000_000


def test_a_genuine_result_still_loads(good: Path) -> None:
    """The genuine file passes every check and loads to the same samples."""
    loaded = SimulationResult.load(good)
    assert loaded.t.size == 201
    assert loaded.q.shape == (201, 2)
