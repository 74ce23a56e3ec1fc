"""The any-arm default run's whole call, and a 1,000-run any-arm sweep, beside the reference.

Usage::

    .venv/bin/python benchmarks/bench_any_arm_speed.py [--repeat 3] [--quick] [--no-sweep]

Rows (medians of ``--repeat``, interleaved with ``paper_reference.simulate`` so that the
ratio to the hand-written reference is taken under the same load): the default-rule run
(``scenario_from_arm`` with ±20 %/±30 % errors, seed 0, 10 s, then ``simulate(scenario)``,
the whole call: resolution, backend, integration, record) on Panda (7 DOF), xArm7 (7 DOF)
and UR5 (6 DOF). Then the sweep: UR5, 10 drawn targets × 100 seeds, continuous time, on a
local cluster of 2 worker processes (``--quick``: 2 × 10). ``bench_speed.py`` imports
:func:`any_arm_rows` and :func:`arm_sweep`.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_reference  # noqa: E402

import rled_control as rc  # noqa: E402
from rled_control.design.from_arm import start_configuration  # noqa: E402

HORIZON = 10.0  # [s]
ARMS = {"panda": "panda_hand_tcp", "xarm7": "link_eef", "ur5": "tool0"}
OFFSET = (0.1, -0.1, 0.1)  # [m] the target from the start's tip
GOAL_PANDA = 200.0  # × real time, the whole call
SWEEP_GOAL = 120.0  # [s] 1,000 runs on 2 workers


def default_scenario(name: str) -> rc.Scenario:
    """The arm's default-rule scenario (10 s, a target 0.17 m from the start's tip)."""
    arm = rc.ArmModel.from_example_robot_data(name, tip=ARMS[name])
    target = arm.position(start_configuration(arm)) + OFFSET
    return rc.scenario_from_arm(
        arm,
        target,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=0,
        horizon=HORIZON,
        example_robot_data=name,
    )


def interleaved(functions: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median wall time [s] of each function, run one after the other ``repeat`` times."""
    times: dict[str, list[float]] = {name: [] for name in functions}
    for _ in range(repeat):
        for name, function in functions.items():
            started = time.perf_counter()
            function()
            times[name].append(time.perf_counter() - started)
    return {name: statistics.median(values) for name, values in times.items()}


def any_arm_rows(repeat: int) -> tuple[list[str], list[str]]:
    """The rows' table lines, and the goals missed."""
    lines = [
        "| any-arm default run, 10 s, whole simulate(scenario) | wall [s] | × real time "
        "| reference paper case [s] | × the reference | backend |",
        "|---|---|---|---|---|---|",
    ]
    missed = []
    for name in ARMS:
        scenario = default_scenario(name)
        backend = rc.simulate(scenario, progress=False).record.backend
        wall = interleaved(
            {
                "run": lambda s=scenario: rc.simulate(s, progress=False),
                "reference": paper_reference.simulate,
            },
            repeat,
        )
        factor = HORIZON / wall["run"]
        used = None if backend is None else backend.name
        lines.append(
            f"| {name} | {wall['run']:.3f} | {factor:.0f} | {wall['reference']:.3f} "
            f"| {wall['reference'] / wall['run']:.2f} | {used} |"
        )
        if name == "panda" and factor < GOAL_PANDA:
            missed.append(f"panda whole call: {factor:.0f}× real time < {GOAL_PANDA:.0f}×")
    return lines, missed


def arm_sweep(targets: int, seeds: int, workers: int = 2) -> tuple[list[str], list[str]]:
    """The UR5 sweep's lines (wall time, outcomes), and the goal missed."""
    from distributed import Client

    from rled_control.sweep import SweepSpec, local_cluster, run_sweep

    with tempfile.TemporaryDirectory() as scratch:
        spec = SweepSpec(
            name="ur5_bench",
            bases=[{"robot": "ur5", "tip": "tool0"}],
            targets=targets,
            seeds=seeds,
            kinematic_error=(0.2,),
            actuator_error=(0.3,),
            out=Path(scratch) / "sweep",
        )
        with local_cluster(workers) as cluster, Client(cluster) as client:
            started = time.perf_counter()
            frame: Any = run_sweep(spec, client, progress=False, report=False)
            elapsed = time.perf_counter() - started
    runs = len(frame)
    reasons = frame["reason"].value_counts().to_dict()
    lines = [
        f"UR5 sweep, {targets} targets × {seeds} seeds = {runs} runs on {workers} workers: "
        f"{elapsed:.1f} s wall ({60 * runs / elapsed:.0f} runs/min), mean task "
        f"{frame['task_time'].mean():.3f} s, median {frame['task_time'].median():.3f} s; "
        f"reasons {reasons}"
    ]
    missed = []
    if runs >= 1000 and elapsed > SWEEP_GOAL:
        missed.append(f"1,000-run sweep: {elapsed:.0f} s > {SWEEP_GOAL:.0f} s")
    return lines, missed


def main() -> int:
    """Print the rows and the sweep."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="a 2 × 10 sweep")
    parser.add_argument("--no-sweep", action="store_true")
    args = parser.parse_args()
    lines, missed = any_arm_rows(args.repeat)
    print("\n".join(lines))
    if not args.no_sweep:
        sweep_lines, sweep_missed = arm_sweep(2 if args.quick else 10, 10 if args.quick else 100)
        print("\n" + "\n".join(sweep_lines))
        missed += sweep_missed
    if missed:
        print("\nmissed: " + "; ".join(missed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
