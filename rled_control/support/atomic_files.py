"""Files written whole or not at all: a temporary file beside the target, then a rename.

A file written in place is truncated first and filled as the bytes come: a full disk, an
I/O error or an interrupt midway leaves an empty or cut-short file where the previous one
was. :func:`write_atomically` writes to a new temporary file in the target's folder (the
same file system, so the rename is atomic), and only when every byte is written replaces
the target with it (``os.replace``); on any failure the temporary file is removed and the
target is untouched: the previous file, or none. ``SimulationResult.save`` writes
``result.npz`` the same way.

The temporary file is created with the permissions a plain ``open`` would give (0o666 less
the umask), so the file that replaces the target is as readable as one written in place.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["write_atomically", "write_bytes_atomically"]

#: Suffix of the temporary files (``.<name>.<random>.partial``), hidden beside the target.
PARTIAL_SUFFIX = ".partial"


def _temporary_beside(target: Path) -> tuple[int, Path]:
    """Create a new, empty temporary file in ``target``'s folder; its descriptor and path."""
    while True:
        path = target.with_name(f".{target.name}.{secrets.token_hex(4)}{PARTIAL_SUFFIX}")
        try:
            return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), path
        except FileExistsError:  # pragma: no cover (a 32-bit random name taken)
            continue


def write_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Write a file by ``write(stream)`` into a temporary file, then rename it onto ``path``.

    Args:
        path: the file to write (its folder must exist).
        write: writes the file's bytes to the binary stream it is given.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OSError: the temporary file cannot be created, written or renamed (the target is
            then untouched and no temporary file is left); whatever ``write`` raises goes on
            the same way.
    """
    target = Path(path)
    handle, temporary = _temporary_beside(target)
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return target


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole or not at all (:func:`write_atomically`)."""
    return write_atomically(path, lambda stream: stream.write(data))
