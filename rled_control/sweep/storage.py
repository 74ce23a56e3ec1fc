"""A sweep's folder: the write-ahead log of finished runs, the table, the spec.

Files in the output folder:

* ``runs.jsonl`` — the **log**: one JSON line per finished run, appended and flushed as
  each run finishes, so a crash or Ctrl-C loses no finished run. A torn last line (the
  process died while writing it) is skipped when read. The log is the record; everything
  else is derived from it.
* ``runs.parquet`` — the **table**: one row per planned run in the plan's order, rebuilt
  from the log when the sweep ends or is interrupted. A planned run without a logged row
  (the sweep stopped first) has ``status`` ``interrupted``.
* ``spec.yaml`` — the spec as run (defaults filled in, paths absolute):
  ``rled-control sweep DIR/spec.yaml`` resumes it.
* ``sweep.lock`` — the folder's lock (:class:`FolderLock`), held by the sweep writing to it:
  a second sweep on the same folder is refused (:class:`SweepFolderBusyError`) instead of
  running every run again and writing the same files. While held it names its holder.

A file that cannot be written (a full disk, a lost permission) is a :class:`SweepWriteError`
that names it.

Resume: a run whose id is in the log is not run again. A run appears in the table once,
however often it was logged (a log line is never written twice for one id by one sweep,
and the first line wins when reading).
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import json
import os
import socket
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, TextIO

from rled_control.errors import RLEDControlError
from rled_control.sweep.rows import INTERRUPTED, OUTCOME_COLUMNS, failure_row

if TYPE_CHECKING:
    import pandas as pd

    from rled_control.sweep.plan import SweepPlan

#: The log of finished runs.
LOG_FILE = "runs.jsonl"
#: The table.
TABLE_FILE = "runs.parquet"
#: The spec as run.
SPEC_FILE = "spec.yaml"
#: The folder's lock.
LOCK_FILE = "sweep.lock"
#: Columns after the inputs, in the table's order.
RESULT_COLUMNS = (
    "status",
    "reached",
    "reason",
    "reason_detail",
    *(column.name for column in OUTCOME_COLUMNS),
    "task_time",
)
#: The table's type of each result column (the input columns keep the types of their values).
RESULT_KINDS = {
    "run_id": "str",
    "status": "str",
    "reached": "bool",
    "reason": "str",
    "reason_detail": "str",
    **{column.name: column.kind for column in OUTCOME_COLUMNS},
    "task_time": "float",
}
#: Reason given to a run that the sweep did not finish.
INTERRUPTED_REASON = "the sweep stopped before this run finished; run the sweep again to resume"


class SweepWriteError(RLEDControlError, OSError):
    """A file of the sweep's folder could not be written (e.g. the disk is full).

    Attributes:
        path: the file.
        what: what it is, e.g. ``"log of finished runs"``.
        reason: the system's reason, e.g. ``"No space left on device"``.
    """

    def __init__(self, path: Path | str, what: str, error: OSError) -> None:
        self.path = str(path)
        self.what = what
        self.reason = error.strerror or str(error)
        super().__init__(f"cannot write the sweep's {what} '{path}': {self.reason}")
        self.errno = error.errno

    def __str__(self) -> str:
        return str(self.args[0])


@contextlib.contextmanager
def writing(path: Path | str, what: str) -> Iterator[None]:
    """Turn an ``OSError`` raised inside into a :class:`SweepWriteError` naming ``path``.

    A failed ``write`` or ``flush`` (``ENOSPC``: the disk is full) gives an ``OSError``
    without a file name; this one names the file and what it is.
    """
    try:
        yield
    except SweepWriteError:
        raise
    except OSError as error:
        raise SweepWriteError(path, what, error) from error


class SweepFolderBusyError(RLEDControlError, BlockingIOError):
    """Another sweep holds the output folder's lock.

    Attributes:
        folder: the output folder.
        holder: who holds it, as the holder wrote it (pid, host, since when), or ``None``
            when it has not written it yet.
    """

    def __init__(self, folder: Path | str, holder: str | None) -> None:
        self.folder = str(folder)
        self.holder = holder
        by = f" ({holder})" if holder else ""
        super().__init__(
            f"the sweep folder '{folder}' is in use by another sweep{by}; wait for it to "
            "finish (or stop it), or give another --out"
        )

    def __str__(self) -> str:
        return str(self.args[0])


class FolderLock:
    """An exclusive lock on a sweep's folder (``flock`` of :data:`LOCK_FILE`), not waited for.

    The lock belongs to the open file, so it is released when the process ends however it
    ends (even by SIGKILL): a stale lock file never blocks a later sweep. The file stays (a
    removed file could be locked anew by a third sweep while a second still holds the old
    one); while held it names the holder.

    Attributes:
        path: the lock file.
    """

    def __init__(self, folder: Path | str) -> None:
        self.path = Path(folder) / LOCK_FILE
        self._file: TextIO | None = None

    def __enter__(self) -> FolderLock:
        """Take the lock.

        Raises:
            SweepFolderBusyError: another process holds it.
            SweepWriteError: the lock file cannot be created.
        """
        with writing(self.path, "lock file"):
            handle = self.path.open("a+", encoding="utf-8")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or None
            handle.close()
            raise SweepFolderBusyError(self.path.parent, holder) from None
        since = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
        with writing(self.path, "lock file"):
            handle.truncate(0)
            handle.write(f"pid {os.getpid()} on {socket.gethostname()}, since {since}\n")
            handle.flush()
        self._file = handle
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._file is None:
            return
        with contextlib.suppress(OSError):
            self._file.truncate(0)  # no holder any more
        fcntl.flock(self._file, fcntl.LOCK_UN)
        self._file.close()
        self._file = None


class RunLog:
    """The append-only log ``runs.jsonl`` of finished rows.

    Use as a context manager to append; :meth:`read` works without opening.

    Attributes:
        path: the log file.
        skipped_lines: lines the last :meth:`read` could not parse (a torn last line).
    """

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / LOG_FILE
        self.skipped_lines = 0
        self._file: TextIO | None = None
        self._written: set[str] = set()

    def read(self) -> dict[str, dict[str, Any]]:
        """The logged rows by run id (the first row of an id wins)."""
        rows: dict[str, dict[str, Any]] = {}
        self.skipped_lines = 0
        if not self.path.is_file():
            return rows
        with self.path.open(encoding="utf-8") as lines:
            for line in lines:
                if not line.strip():
                    continue
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    self.skipped_lines += 1
                    continue
                if isinstance(row, dict) and isinstance(row.get("run_id"), str):
                    rows.setdefault(row["run_id"], row)
                else:
                    self.skipped_lines += 1
        return rows

    def __enter__(self) -> RunLog:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._written = set(self.read())
        torn = (
            self.path.is_file()
            and self.path.stat().st_size > 0
            and not _ends_with_newline(self.path)
        )
        with writing(self.path, "log of finished runs"):
            self._file = self.path.open("a", encoding="utf-8")
            if torn:  # end the torn line, so that the next row starts on its own line
                self._file.write("\n")
        return self

    def append(self, row: Mapping[str, Any]) -> bool:
        """Log a finished row and flush it; ``False`` (and nothing written) if already logged."""
        if self._file is None:
            raise RuntimeError("RunLog.append outside `with RunLog(folder) as log:`")
        run_id = str(row["run_id"])
        if run_id in self._written:
            return False
        with writing(self.path, "log of finished runs"):
            self._file.write(json.dumps(dict(row), default=str) + "\n")
            self._file.flush()
        self._written.add(run_id)
        return True

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._file is None:
            return
        file, self._file = self._file, None
        if kind is not None:  # already failing (or interrupted): that error is the one to see
            with contextlib.suppress(OSError):
                file.close()
            return
        with writing(self.path, "log of finished runs"):
            file.close()


def _ends_with_newline(path: Path) -> bool:
    with path.open("rb") as file:
        file.seek(-1, os.SEEK_END)
        return file.read(1) == b"\n"


def _one_type_per_column(frame: pd.DataFrame, columns: Iterable[str]) -> None:
    """Make input columns that mix types (a ``choice`` of numbers and names) text."""
    for name in columns:
        kinds = {type(v) for v in frame[name] if v is not None and v == v}
        if len(kinds) > 1 and not kinds <= {int, float, bool}:
            frame[name] = [None if v is None else str(v) for v in frame[name]]


def build_table(plan: SweepPlan, rows: Mapping[str, Mapping[str, Any]]) -> pd.DataFrame:
    """The table of a plan: each planned run's logged row, or an ``interrupted`` row."""
    import pandas as pd

    columns = ["run_id", *plan.input_columns, *RESULT_COLUMNS]
    records = [
        {**rows[run.run_id], **dict(run.columns)}
        if run.run_id in rows
        else failure_row(run, INTERRUPTED, INTERRUPTED, INTERRUPTED_REASON)
        for run in plan.runs
    ]
    frame = pd.DataFrame.from_records(
        [{name: record.get(name) for name in columns} for record in records], columns=columns
    )
    _one_type_per_column(frame, plan.input_columns)
    return frame


def write_table(frame: pd.DataFrame, folder: Path) -> Path:
    """Write ``runs.parquet`` atomically (a reader never sees half a table).

    The result columns get the types of :data:`RESULT_KINDS` whatever their values (a column
    of ``reason`` without a failure is still text), so two tables read back alike.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    kinds = {"str": pa.string(), "bool": pa.bool_(), "float": pa.float64()}
    table = pa.Table.from_pandas(frame, preserve_index=False)
    for name, kind in RESULT_KINDS.items():
        index = table.schema.get_field_index(name)
        if index >= 0:
            table = table.set_column(index, name, table.column(index).cast(kinds[kind]))
    path = Path(folder) / TABLE_FILE
    partial = path.with_name(path.name + ".partial")
    try:
        with writing(path, "table"):
            pq.write_table(table, partial)
            os.replace(partial, path)
    except SweepWriteError:
        partial.unlink(missing_ok=True)
        raise
    return path


def read_table(folder: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a sweep's ``runs.parquet``."""
    import pandas as pd

    return pd.read_parquet(Path(folder) / TABLE_FILE)
