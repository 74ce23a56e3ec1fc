"""Output files are written whole or not at all (rled_control.support.atomic_files).

A full disk is simulated where the bytes are written: the stream a file is opened with
(``io.open``, under ``Path.write_text`` and ``os.fdopen`` alike) or the figure's PNG
serializer writes part of the bytes, then fails with ENOSPC. What must be left: the previous
file, unchanged, and no other file (no temporary one).
"""

from __future__ import annotations

import errno
import io
import os
from pathlib import Path
from typing import Any

import pytest
from matplotlib.figure import Figure

from rled_control.commands.paths import OutputPathError, write_text
from rled_control.results.figures import save_figures
from rled_control.support.atomic_files import write_atomically
from tests.test_plots import synthetic_result


def _disk_full() -> OSError:
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


class _FillingStream:
    """A writable stream that takes half of the first write, then fails as a full disk."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, data: Any) -> int:
        self._stream.write(data[: max(1, len(data) // 2)])
        self._stream.flush()
        raise _disk_full()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)

    def __enter__(self) -> _FillingStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stream.close()


def _fill_the_disk(monkeypatch: pytest.MonkeyPatch) -> None:
    """From now on, a file opened for writing fills the disk halfway through its first write."""
    real_open = io.open

    def opening(file: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        stream = real_open(file, mode, *args, **kwargs)
        return _FillingStream(stream) if any(flag in mode for flag in "wax") else stream

    monkeypatch.setattr(io, "open", opening)


def test_summary_text_on_a_full_disk_leaves_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """write_text (summary.json, scenario.yaml): ENOSPC midway leaves the old file, no other.

    The error is the command line's OutputPathError with the system's reason.
    """
    path = tmp_path / "summary.json"
    previous = '{"previous": true}\n'
    path.write_text(previous, encoding="utf-8")
    _fill_the_disk(monkeypatch)
    with pytest.raises(OutputPathError, match="No space left on device"):
        write_text(path, '{"new": ' + "1" * 10_000 + "}\n", "summary file")
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == previous
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_a_first_write_on_a_full_disk_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without a previous file, a failed write leaves nothing: no empty or cut-short file."""
    _fill_the_disk(monkeypatch)
    with pytest.raises(OutputPathError):
        write_text(tmp_path / "summary.json", "x" * 10_000, "summary file")
    assert list(tmp_path.iterdir()) == []


def test_figures_on_a_full_disk_leave_the_previous_png(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """save_figures: the PNG serializer failing midway leaves the previous PNG, no other file."""
    result = synthetic_result()
    (first,) = save_figures(result, tmp_path, dpi=20, names=["currents"])
    previous = first.read_bytes()

    def failing_savefig(self: Figure, target: Any, **kwargs: Any) -> None:
        data = b"\x89PNG\r\n\x1a\n" + b"\0" * 1000  # the start of a PNG, then the disk is full
        if isinstance(target, str | os.PathLike):
            with open(target, "wb") as stream:
                stream.write(data)
        else:
            target.write(data)
        raise _disk_full()

    monkeypatch.setattr(Figure, "savefig", failing_savefig)
    with pytest.raises(OSError, match="No space left on device"):
        save_figures(result, tmp_path, dpi=20, names=["currents"])
    assert first.read_bytes() == previous
    assert sorted(p.name for p in tmp_path.iterdir()) == ["currents.png"]


def test_written_files_have_the_permissions_of_a_plain_open(tmp_path: Path) -> None:
    """A file written atomically is as readable as one ``open`` creates (0o666 less umask)."""
    umask = os.umask(0o022)
    try:
        plain = tmp_path / "plain"
        plain.write_bytes(b"x")
        written = write_atomically(tmp_path / "atomic", lambda stream: stream.write(b"x"))
    finally:
        os.umask(umask)
    assert written.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777 == 0o644
