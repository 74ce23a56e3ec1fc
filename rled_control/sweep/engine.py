"""Running a sweep on Dask distributed: a local cluster, an existing one, or in-process.

:func:`run_sweep` plans the spec (every check before anything runs), skips the runs already
in the output folder's log, runs the rest, and writes each row to the log as it finishes
(:mod:`rled_control.sweep.storage`); at the end, or when interrupted, it rebuilds
``runs.parquet`` and ``report.md``.

Where the runs go:

* ``client`` given: that Dask client's cluster (``rled-control sweep --scheduler
  tcp://HOST:PORT`` connects one with :func:`connect`);
* ``workers=1``: in this process, one run after the other, without Dask (for debugging:
  breakpoints and tracebacks work);
* otherwise a :class:`distributed.LocalCluster` of ``workers`` processes (default: one per
  core), one thread each, started and closed here.

On a cluster the runs are submitted as independent tasks, at most
:data:`TASKS_PER_THREAD` per worker thread in flight; :class:`distributed.as_completed` says
which finished, and their rows are fetched here (:func:`_collect`). A worker that dies
mid-run has its task rerun elsewhere by the scheduler; a run that kills
:data:`ALLOWED_FAILURES` workers becomes an ``error`` row. Each run id is logged once, so
the table holds every run exactly once. Every run is seeded
from its own inputs (:mod:`rled_control.sweep.plan`), so the rows do not depend on the
number of workers or on which worker ran what.
"""

from __future__ import annotations

import importlib.metadata
import itertools
import logging
import os
import sys
from collections import Counter
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from rled_control.errors import RLEDControlError
from rled_control.sweep.extra import check_sweep_extra
from rled_control.sweep.plan import PlannedRun, SweepPlan, plan_sweep
from rled_control.sweep.rows import ERROR, STATUSES, execute_run, failure_row
from rled_control.sweep.spec import SweepSpec, load_sweep_spec
from rled_control.sweep.storage import (
    SPEC_FILE,
    FolderLock,
    RunLog,
    build_table,
    read_table,
    write_table,
    writing,
)

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client

#: Seconds to wait for a scheduler to answer (and for it to have a worker).
SCHEDULER_TIMEOUT = 10.0
#: Tasks in flight per worker thread: enough to keep every worker busy between two
#: completions, few enough that a large sweep is not one huge task graph.
TASKS_PER_THREAD = 4
#: Completions between two looks at the cluster's size (workers may join or leave).
RESIZE_EVERY = 16
#: How many workers a run may kill before it is given up (Dask's
#: ``distributed.scheduler.allowed-failures`` default).
ALLOWED_FAILURES = 3
#: Attempts at fetching a finished task's row before the cluster is taken as lost.
FETCH_ATTEMPTS = 3
#: Prefix of a run's task key on the cluster.
TASK_PREFIX = "rled-run-"


class SchedulerUnreachableError(RLEDControlError, ConnectionError):
    """No Dask scheduler answered at the address within the timeout.

    Attributes:
        address: the scheduler's address.
        timeout: seconds waited.
    """

    def __init__(self, address: str, timeout: float, cause: str) -> None:
        self.address = address
        self.timeout = timeout
        super().__init__(
            f"no Dask scheduler answered at {address} within {timeout:g} s ({cause}); start one "
            "with `dask scheduler` and workers with `dask worker ADDRESS`, or leave out "
            "--scheduler to run on a local cluster"
        )


class WorkerEnvironmentError(RLEDControlError, RuntimeError):
    """A worker lacks rled-control, has another version, or the cluster has no worker.

    Attributes:
        problems: worker address → what is wrong there.
    """

    def __init__(self, problems: dict[str, str]) -> None:
        self.problems = problems
        listing = "; ".join(f"{worker}: {problem}" for worker, problem in problems.items())
        super().__init__(
            f"the cluster cannot run the sweep: {listing}. Every worker needs this "
            f"rled-control ({_version()}) with its sweep extra installed"
        )


class ClusterLostError(RLEDControlError, RuntimeError):
    """The cluster stopped answering mid-sweep; finished runs are kept for a resume."""


def _version() -> str:
    return importlib.metadata.version("rled-control")


def connect(address: str, timeout: float = SCHEDULER_TIMEOUT) -> Client:
    """A Dask client of the scheduler at ``address`` (``tcp://HOST:PORT``).

    Raises:
        SchedulerUnreachableError: nothing answered within ``timeout`` seconds.
    """
    from distributed import Client

    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as error:
        raise SchedulerUnreachableError(address, timeout, type(error).__name__) from None


def local_cluster(workers: int | None = None) -> Any:
    """A :class:`distributed.LocalCluster`: ``workers`` processes (default one per core).

    Each worker has one thread (a run is single-threaded; Dask already limits BLAS to one
    thread per worker). Everything listens on 127.0.0.1 only; the scheduler's web server
    (the dashboard, when bokeh is installed) takes a free port, so several sweeps can run
    side by side.
    """
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR,
    )


def _import_plugins(plugins: tuple[str, ...]) -> str | None:
    """On a worker: import the plug-ins; ``None``, or what went wrong (a row would say it too)."""
    from rled_control.config.plugins import load_plugins

    try:
        load_plugins(plugins)
    except RLEDControlError as error:
        return str(error)
    return None


def check_workers(
    client: Client, timeout: float = SCHEDULER_TIMEOUT, plugins: tuple[str, ...] = ()
) -> int:
    """The cluster's worker threads, after checking every worker has this rled-control.

    With ``plugins``, every worker also imports them now (each run imports them again before
    it is built, a no-op once done, so a worker that joins later has them too).

    Raises:
        WorkerEnvironmentError: no worker joined within ``timeout``, a worker lacks
            rled-control or has another version, or cannot import a plug-in.
    """
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise WorkerEnvironmentError(
            {"(scheduler)": f"no worker joined within {timeout:g} s"}
        ) from None
    mine = _version()
    versions = client.run(importlib.metadata.version, "rled-control", on_error="return")
    problems = {
        worker: (
            f"rled-control is not installed ({version})"
            if isinstance(version, BaseException)
            else f"rled-control {version}, not {mine}"
        )
        for worker, version in versions.items()
        if version != mine
    }
    if problems:
        raise WorkerEnvironmentError(problems)
    if plugins:
        imported = client.run(_import_plugins, tuple(plugins), on_error="return")
        failed = {
            worker: f"{type(outcome).__name__}: {outcome}"
            if isinstance(outcome, BaseException)
            else str(outcome)
            for worker, outcome in imported.items()
            if outcome is not None
        }
        if failed:
            raise WorkerEnvironmentError(failed)
    return sum(client.nthreads().values())


class _Progress:
    """A tqdm bar of the runs to go, with the count of each status and the ETA."""

    def __init__(self, total: int, name: str, enabled: bool) -> None:
        from tqdm import tqdm

        self.counts: Counter[str] = Counter()
        self._bar = tqdm(
            total=total, desc=name, unit="run", disable=not enabled, dynamic_ncols=True
        )

    def update(self, row: dict[str, Any]) -> None:
        self.counts[str(row["status"])] += 1
        self._bar.set_postfix_str(
            " ".join(f"{s} {self.counts[s]}" for s in STATUSES if self.counts[s]), refresh=False
        )
        self._bar.update(1)

    def __enter__(self) -> _Progress:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._bar.close()


def _run_in_process(runs: Iterable[PlannedRun], log: RunLog, progress: _Progress) -> None:
    for run in runs:
        row = execute_run(run)
        log.append(row)
        progress.update(row)


def _is_killed_worker(error: BaseException) -> bool:
    from distributed.scheduler import KilledWorker

    return isinstance(error, KilledWorker)


def _collect(future: Any) -> Any:
    """A finished task's row, or the exception the cluster gave for it (``KilledWorker``).

    The result is fetched here, in this thread, rather than by ``as_completed``: a fault of
    the connection while fetching (seen as an ``AssertionError`` deep in tornado under load)
    would otherwise kill ``as_completed``'s own tracking of the future and leave the sweep
    waiting for it forever. Such a fault is retried :data:`FETCH_ATTEMPTS` times.

    Raises:
        ClusterLostError: the task was cancelled, or fetching failed every time.
    """
    failure: BaseException | None = None
    for _ in range(FETCH_ATTEMPTS):
        if future.status == "error":
            return future.exception()
        if future.status == "cancelled":
            break
        try:
            return future.result()
        except Exception as error:  # noqa: BLE001 (a comm fault: fetch again)
            failure = error
    raise ClusterLostError(
        f"the cluster stopped answering for task {future.key} ({failure!r}); the finished "
        "runs are kept: run the sweep again to resume"
    ) from failure


def _run_on_cluster(
    client: Client, runs: Iterable[PlannedRun], log: RunLog, progress: _Progress
) -> None:
    from distributed import as_completed

    queue_runs = list(runs)
    threads = check_workers(client, plugins=queue_runs[0].plugins if queue_runs else ())
    runs = queue_runs
    queue: Iterator[PlannedRun] = iter(runs)
    in_flight: dict[str, tuple[PlannedRun, Any]] = {}
    # this client's loop: a client of --scheduler is not the default client (connect), and
    # as_completed() without a loop would look for the default one ("No clients found")
    completed = as_completed(loop=client.loop)

    def refill(capacity: int) -> None:
        for run in itertools.islice(queue, max(capacity - len(in_flight), 0)):
            future = client.submit(execute_run, run, key=TASK_PREFIX + run.run_id, retries=0)
            in_flight[str(future.key)] = (run, future)
            completed.add(future)

    capacity = TASKS_PER_THREAD * threads
    refill(capacity)
    try:
        for done, future in enumerate(completed, start=1):
            run, _ = in_flight.pop(str(future.key))
            result = _collect(future)
            if isinstance(result, BaseException):
                if not _is_killed_worker(result):
                    raise ClusterLostError(
                        f"the task of run {run.run_id} failed on the cluster "
                        f"({type(result).__name__}: {result}); the finished runs are kept: run "
                        "the sweep again to resume"
                    ) from result
                result = failure_row(
                    run,
                    ERROR,
                    "KilledWorker",
                    f"the run killed {ALLOWED_FAILURES} workers ({result})",
                )
            if log.append(result):
                progress.update(result)
            future.release()
            if done % RESIZE_EVERY == 0:
                capacity = TASKS_PER_THREAD * max(sum(client.nthreads().values()), 1)
            refill(capacity)
    finally:
        pending = [future for _, future in in_flight.values()]
        if pending:
            client.cancel(pending)


def run_sweep(
    spec: SweepSpec | str | os.PathLike[str],
    client: Client | None = None,
    *,
    workers: int | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
    report: bool = True,
) -> pd.DataFrame:
    """Run a sweep and return its table (one row per planned run, in the plan's order).

    Args:
        spec: a :class:`~rled_control.sweep.spec.SweepSpec`, or a spec file.
        client: a Dask client to run on (default: a local cluster, or in-process for
            ``workers=1``).
        workers: worker processes of the local cluster (default: one per core); 1 runs
            in this process, without Dask. Ignored with ``client``.
        out: output folder (default: the spec's ``out_dir``).
        progress: show a progress bar with the ETA (default: when stderr is a terminal).
        report: also write ``report.md`` and its figures.

    Returns:
        The table written to ``runs.parquet``; see :mod:`rled_control.sweep.rows` for its
        columns.

    Raises:
        SweepExtraMissingError: the sweep extra is not installed (nothing has run).
        SweepSpecError: the spec is invalid (nothing has run).
        SweepFolderBusyError: another sweep is writing to the output folder (nothing has
            run or been written).
        SweepWriteError: a file of the folder could not be written (it is named).
        WorkerEnvironmentError: a worker lacks this rled-control.
        ClusterLostError: the cluster stopped answering (finished rows kept).
        KeyboardInterrupt: passed on after the table and the report are written (Ctrl-C,
            or SIGTERM under the command line; the interrupted runs have no row, so a
            resumed sweep runs them).
    """
    check_sweep_extra()
    if not isinstance(spec, SweepSpec):
        spec = load_sweep_spec(spec)
    plan = plan_sweep(spec)
    folder = Path(out) if out is not None else spec.out_dir
    folder.mkdir(parents=True, exist_ok=True)
    with FolderLock(folder):  # one sweep per folder, from before spec.yaml to the report
        spec_path = folder / SPEC_FILE
        with writing(spec_path, "spec"):
            spec_path.write_text(spec.to_yaml(), encoding="utf-8")
        log = RunLog(folder)
        done = log.read()
        todo = [run for run in plan.runs if run.run_id not in done]
        enabled = sys.stderr.isatty() if progress is None else progress
        try:
            with log, _Progress(len(todo), spec.sweep_name, enabled and bool(todo)) as bar:
                if client is not None and todo:
                    _run_on_cluster(client, todo, log, bar)
                elif workers == 1 or not todo:
                    _run_in_process(todo, log, bar)
                else:
                    from distributed import Client

                    with local_cluster(workers) as cluster, Client(cluster) as local:
                        _run_on_cluster(local, todo, log, bar)
        except BaseException as failure:  # interrupted or failed: still write the table
            try:
                _finish(plan, log, folder, report)
            except OSError:
                if not isinstance(failure, OSError):
                    raise
                # the disk that refused a write refuses the table too: report the first
            raise
        return _finish(plan, log, folder, report)


def _finish(plan: SweepPlan, log: RunLog, folder: Path, report: bool) -> pd.DataFrame:
    write_table(build_table(plan, log.read()), folder)
    frame = read_table(folder)  # exactly what is on disk
    frame.attrs["axes"] = list(plan.axes)
    if report:
        from rled_control.sweep.report import write_report

        write_report(frame, plan, folder)
    return frame
