"""Sweep engine: runs per minute on one and two local Dask workers, and the overhead per run.

Every repeat times the same planned runs (the paper's case 1, 10 s, continuous time, seeded
kinematic errors) four ways, in this order:

* **direct**: a loop that builds each run's scenario and simulates it, no engine (the cost
  of the runs themselves);
* **in-process**: ``run_sweep(..., workers=1)`` (the engine without Dask: log, table);
* **1 worker** and **2 workers**: ``run_sweep`` on a ``LocalCluster`` of 1 and of 2 worker
  processes, started and warmed up before the timing (imports done on every worker).

The throughput ratio 2 workers / 1 worker is taken within each repeat, beside the same ratio
for a plain CPU-bound loop run in one and then two processes (what the machine offers two
processes at that moment: 2.0 when two cores are free); the mean task time
of each shows how much the two workers slow each other (and are slowed by other work on the
machine). The overhead per run is measured inside each sweep, so that a change of the
machine's load between two measurements cannot enter it: the time per run spent away from
the worker's run function (scheduling, sending the run, fetching and writing its row), i.e.
elapsed / runs − mean task time, against the mean task time. With 2 workers the same
difference, workers × elapsed / runs − mean task time, also holds the wait for the last run
(the tail of a sweep of few runs). "vs direct" compares whole sweeps with the direct loop run
at another moment; it moves with the load. The report (figures) is not timed: it is written
once per sweep, not per run. Goals (``--check`` fails when one is missed): ratio ≥ 1.7,
overhead ≤ 5 % of a run.

    .venv/bin/python benchmarks/bench_sweep.py --repeat 3
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
RATIO_GOAL = 1.7
OVERHEAD_GOAL = 0.05


def _spec(runs: int, horizon: float, out: Path) -> Any:
    from rled_control.sweep import SweepSpec

    levels = (0.1, 0.2, 0.3)
    return SweepSpec(
        name="bench",
        bases=[{"config": CASE1}],
        kinematic_error=levels,
        seeds=max(runs // len(levels), 1),
        overrides={"horizon": horizon},
        out=out,
    )


#: A CPU-bound loop of about a second, run in 1 and then in 2 processes at once.
_SPIN = "x = 0\nfor i in range(15_000_000):\n    x += i\n"


def _machine_ratio() -> float:
    """How many cores' worth of CPU two processes get here and now.

    The throughput of two concurrent copies of a CPU-bound loop over that of one: 2.0 on an
    idle 2-core machine, less when other work takes a core.
    """
    import subprocess

    def wall(copies: int) -> float:
        start = time.perf_counter()
        processes = [subprocess.Popen([sys.executable, "-c", _SPIN]) for _ in range(copies)]
        for process in processes:
            process.wait()
        return time.perf_counter() - start

    return 2 * wall(1) / wall(2)


def _direct(spec: Any) -> float:
    from rled_control.scenario import simulate
    from rled_control.sweep import plan_sweep
    from rled_control.sweep.recipe import scenario_for_run

    runs = plan_sweep(spec).runs
    start = time.perf_counter()
    for run in runs:
        simulate(scenario_for_run(run.recipe, run.inputs, run.overrides).resolve(), progress=False)
    return time.perf_counter() - start


def _swept(spec: Any, client: Any = None) -> tuple[float, float]:
    """Elapsed time of a sweep into a fresh folder, and its mean task time."""
    from rled_control.sweep import run_sweep

    start = time.perf_counter()
    frame = run_sweep(spec, client, workers=1, progress=False, report=False)
    elapsed = time.perf_counter() - start
    if not (frame["status"] == "ok").all():
        raise RuntimeError(f"benchmark runs failed: {frame['reason'].unique()}")
    return elapsed, float(frame["task_time"].mean())


def _repeat(runs: int, horizon: float, root: Path, client_1: Any, client_2: Any) -> dict:
    """One repeat: the same runs direct, in-process, on 1 worker and on 2 workers."""
    from rled_control.sweep import plan_sweep

    count = len(plan_sweep(_spec(runs, horizon, root / "plan")).runs)
    machine = _machine_ratio()
    direct = _direct(_spec(runs, horizon, root / "direct"))
    in_process, _ = _swept(_spec(runs, horizon, root / "in-process"))
    one_worker, task_1 = _swept(_spec(runs, horizon, root / "one"), client_1)
    two_workers, task_2 = _swept(_spec(runs, horizon, root / "two"), client_2)
    return {
        "direct per run [s]": direct / count,
        "in-process vs direct [%]": 100 * (in_process - direct) / direct,
        "1 worker vs direct [%]": 100 * (one_worker - direct) / direct,
        "1 worker runs/min": 60 * count / one_worker,
        "2 workers runs/min": 60 * count / two_workers,
        "ratio 2/1": one_worker / two_workers,
        "machine ratio 2/1 (CPU loop)": machine,
        "mean task, 1 worker [s]": task_1,
        "mean task, 2 workers [s]": task_2,
        "outside the task, 1 worker [ms]": 1e3 * (one_worker / count - task_1),
        "overhead, 1 worker [% of a run]": 100 * (one_worker / count - task_1) / task_1,
        "outside the task, 2 workers [ms]": 1e3 * (2 * two_workers / count - task_2),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=24, help="runs per sweep (default 24)")
    parser.add_argument("--repeat", type=int, default=3, help="repeats (default 3; medians)")
    parser.add_argument("--horizon", type=float, default=10.0, help="horizon of a run [s]")
    parser.add_argument("--check", action="store_true", help="exit 1 if a goal is missed")
    args = parser.parse_args()

    from distributed import Client

    from rled_control.sweep import local_cluster

    print(f"{os.cpu_count()} cores, load average before: {os.getloadavg()[0]:.2f}")
    results: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        with local_cluster(1) as one, Client(one) as client_1:
            with local_cluster(2) as two, Client(two) as client_2:
                for label, client in (("warm-up 1", client_1), ("warm-up 2", client_2)):
                    _swept(_spec(2 * len(client.nthreads()), 0.5, root / label), client)
                for repeat in range(args.repeat):
                    sample = _repeat(
                        args.runs, args.horizon, root / str(repeat), client_1, client_2
                    )
                    for key, value in sample.items():
                        results.setdefault(key, []).append(value)
                    shown = ", ".join(f"{key} {value:.3g}" for key, value in sample.items())
                    print(f"repeat {repeat + 1}: {shown}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    medians = {key: statistics.median(values) for key, values in results.items()}
    print(
        f"\n{args.runs} runs of the paper's case 1, {args.horizon:g} s, medians of {args.repeat}:\n"
    )
    print("| figure | median |\n|---|---|")
    for key, value in medians.items():
        print(f"| {key} | {value:.3g} |")
    ratio = medians["ratio 2/1"]
    overhead = medians["overhead, 1 worker [% of a run]"] / 100
    print(f"\ngoal: 2 workers >= {RATIO_GOAL}x the runs per minute of 1: {ratio:.2f}x")
    print(f"goal: overhead per run <= {100 * OVERHEAD_GOAL:g} % of a run: {100 * overhead:.1f} %")
    missed = ratio < RATIO_GOAL or overhead > OVERHEAD_GOAL
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    sys.exit(main())
