"""Output paths of the commands, checked before any work is done.

A folder named by ``--out`` must be a folder (or creatable as one) and writable; a file to
write (``--html``, the HTML of ``export``) must not be a folder and must sit under a writable
folder, or one that can be created. Problems are :class:`OutputPathError`, a one-line error
of the command line (exit status 2), raised before a simulation starts rather than after it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from rled_control.errors import RLEDControlError


class OutputPathError(RLEDControlError, OSError):
    """An output file or folder cannot be written.

    Attributes:
        path: the path.
        what: what it is for, e.g. ``"output folder (--out)"``.
        reason: what is wrong.
    """

    def __init__(self, path: Path | str, what: str, reason: str) -> None:
        self.path = str(path)
        self.what = what
        self.reason = reason
        super().__init__(f"cannot write the {what} '{path}': {reason}")


def _existing_ancestor(path: Path) -> Path:
    """The nearest folder or file on the way up from ``path`` that exists."""
    current = path.absolute()
    while not current.exists() and current != current.parent:
        current = current.parent
    return current


def _check_creatable(path: Path, folder: Path, what: str) -> None:
    """Raise (about ``path``) unless ``folder`` exists or can be created, and is writable."""
    ancestor = _existing_ancestor(folder)
    if not ancestor.is_dir():
        raise OutputPathError(path, what, f"'{ancestor}' is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputPathError(path, what, f"'{ancestor}' is not writable")


def output_folder(path: Path, what: str = "output folder (--out)") -> Path:
    """Create the folder ``path`` (with its parents) and check that it is writable.

    Raises:
        OutputPathError: it names an existing file, sits under a file, or cannot be created
            or written (the system's reason, e.g. "Permission denied").
    """
    if path.exists() and not path.is_dir():
        raise OutputPathError(path, what, "it exists and is not a folder")
    _check_creatable(path, path, what)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputPathError(path, what, error.strerror or str(error)) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputPathError(path, what, "the folder is not writable")
    return path


def check_output_file(path: Path, what: str) -> Path:
    """Check, without writing, that the file ``path`` can be written.

    Raises:
        OutputPathError: it is a folder, an existing file that cannot be written, or its
            folder is under a file or cannot be created or written.
    """
    if path.is_dir():
        raise OutputPathError(path, what, "it is a folder; name a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(path, what, "the file is not writable")
    folder = path.absolute().parent
    _check_creatable(path, folder, what)
    if folder.is_dir():  # try it: access() says yes to root where the file system says no
        try:
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as error:
            raise OutputPathError(path, what, error.strerror or str(error)) from None
    return path


def write_text(path: Path, text: str, what: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all; an OSError becomes :class:`OutputPathError`.

    The text goes to a temporary file beside ``path``, renamed onto it once complete
    (:func:`rled_control.support.atomic_files.write_atomically`): a full disk leaves the previous
    file (or none), never an empty or cut-short one.
    """
    from rled_control.support.atomic_files import write_bytes_atomically

    try:
        write_bytes_atomically(path, text.encode("utf-8"))
    except OSError as error:
        raise OutputPathError(path, what, error.strerror or str(error)) from None
    return path
