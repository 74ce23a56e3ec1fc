"""The continuous mode's integrators (issue 23 item 1): SciPy's solver against the kernel's BDF.

Usage::

    nice .venv/bin/python benchmarks/bench_integrator.py [--repeat 5]

Paper case 1 (LSODA, rtol 1e-8, 10 s) and the Panda's any-arm default (BDF, 1e-6, 10 s), on
the compiled backend: the whole ``run_closed_loop`` call with ``integrator: scipy`` and
``compiled``, interleaved, medians of ``--repeat``; the kernel's integration alone
(:meth:`KernelSolver.run`) and its counts; the hand-written reference (paper_reference.py)
in the same process.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_reference  # noqa: E402
from bench_any_arm import arm_scenario, paper_scenario  # noqa: E402

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.compiled import integrate  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402

HORIZON = 10.0  # [s]
INTEGRATION: list[float] = []  # seconds in KernelSolver.run, one per kernel run
COUNTS: list[Any] = []
_run = integrate.KernelSolver.run


def _timed_run(self: integrate.KernelSolver, *args: Any, **kwargs: Any) -> None:
    started = time.perf_counter()
    try:
        _run(self, *args, **kwargs)
    finally:
        INTEGRATION.append(time.perf_counter() - started)
        COUNTS.append(self.state()[2:])


integrate.KernelSolver.run = _timed_run  # type: ignore[method-assign]


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    panda = ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp")
    rows = {"paper": paper_scenario("continuous"), "panda": arm_scenario(panda, "continuous", 10.0)}
    print(
        "| run, 10 s | SciPy [s] | kernel [s] | kernel × real time | kernel integration [s] "
        "| × real time | evaluations, steps, Jacobians, LUs |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, resolved in rows.items():
        times: dict[str, list[float]] = {"scipy": [], "compiled": [], "reference": []}
        INTEGRATION.clear()
        for _ in range(args.repeat):
            for integrator in ("scipy", "compiled"):
                settings = dataclasses.replace(
                    resolved.simulation, backend="compiled", integrator=integrator
                )
                plant, controller = resolved.plant(), resolved.controller()
                started = time.perf_counter()
                run_closed_loop(plant, controller, resolved.q0, HORIZON, settings, progress=False)
                times[integrator].append(time.perf_counter() - started)
            if name == "paper":
                started = time.perf_counter()
                paper_reference.simulate()
                times["reference"].append(time.perf_counter() - started)
        wall = {key: statistics.median(value) for key, value in times.items() if value}
        alone = statistics.median(INTEGRATION)
        print(
            f"| {name} | {wall['scipy']:.4f} | {wall['compiled']:.4f} "
            f"| {HORIZON / wall['compiled']:.0f} | {alone:.4f} | {HORIZON / alone:.0f} "
            f"| {COUNTS[-1]} |"
        )
        if "reference" in wall:
            print(
                f"|   reference (paper_reference.py) | {wall['reference']:.4f} | | "
                f"kernel {wall['reference'] / wall['compiled']:.1f}× faster | | | |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
