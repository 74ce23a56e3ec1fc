"""The closed loop at compiled speed (issue 12): the goals' table and where a run's time goes.

Usage::

    nice .venv/bin/python benchmarks/bench_speed.py [--repeat 5] [--steps 20000] [--check]

Every figure is the median of ``--repeat`` runs, and the runs of one row are interleaved
(Python path, compiled path, and for the paper case the hand-written reference of
``paper_reference.py``, one after the other in each repeat), so that a ratio compares runs
made under the same load. Rows:

* the paper's case 1 (``configs/paper_case1.yaml``), 10 s, continuous time (LSODA, rtol 1e-8)
  and sampled-data at 1 kHz;
* UR5 and Panda, 10 s, the default rules of ``rled_control.design.from_arm`` (as
  ``bench_any_arm.py``: ±20 % kinematic and ±30 % actuator errors, seed 0; the composite
  term, the joint-limit barrier and the hard stops on), both modes;
* one SP-ID update on the Panda, timed in a tight loop (Python ``SPIDController.step``, and
  the kernel's step timed inside the kernel);
* the paper's case against ``paper_reference.py`` (same solver, tolerances and output);
* the any-arm default run's whole ``simulate(scenario)`` call on Panda, xArm7 and UR5 beside
  the reference, and the 1,000-run UR5 sweep on 2 workers (``bench_any_arm_speed.py``;
  ``--quick``: a 20-run sweep, ``--no-sweep``: none).

Then the profile: right-hand sides per run, wall time per right-hand side inside the solver,
and the right-hand side alone (Python: measure + step + plant derivative; compiled: one
kernel call from Python).

``--check`` exits with status 1 when a goal is missed. The kernel's compile time (first use
on a machine) is printed when it was compiled in this process.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_reference  # noqa: E402
from bench_any_arm import arm_scenario, paper_scenario  # noqa: E402
from bench_any_arm_speed import any_arm_rows, arm_sweep  # noqa: E402

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.compiled.build import load_kernel  # noqa: E402
from rled_control.compiled.describe import describe_loop  # noqa: E402
from rled_control.compiled.loop import CompiledLoop  # noqa: E402
from rled_control.scenario import ResolvedScenario  # noqa: E402
from rled_control.simulation import run as simulation  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402

HORIZON = 10.0  # [s]
GOALS = {  # × real time, or µs, or × faster than the reference
    ("paper", "continuous"): 100.0,
    ("paper", "sampled"): 100.0,
    ("ur5", "continuous"): 50.0,
    ("ur5", "sampled"): 50.0,
    ("panda", "continuous"): 50.0,
    ("panda", "sampled"): 50.0,
}
UPDATE_GOAL = 5.0  # [µs] one SP-ID update, Panda
REFERENCE_GOAL = 5.0  # × faster than the hand-written reference


def scenario(name: str, mode: str) -> ResolvedScenario:
    """The row's scenario (see the module docstring)."""
    if name == "paper":
        return paper_scenario(mode)
    tip = {"ur5": "tool0", "panda": "panda_hand_tcp"}[name]
    return arm_scenario(ArmModel.from_example_robot_data(name, tip=tip), mode, HORIZON)


def run(resolved: ResolvedScenario, backend: str) -> Any:
    """One 10 s run of ``resolved`` on ``backend``."""
    settings = dataclasses.replace(resolved.simulation, backend=backend)
    return run_closed_loop(
        resolved.plant(), resolved.controller(), resolved.q0, HORIZON, settings, progress=False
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


def counted_evaluations(resolved: ResolvedScenario, backend: str) -> int:
    """Right-hand-side evaluations of one continuous run (the solver's, through SOLVERS)."""
    method = resolved.simulation.method
    original = simulation.SOLVERS[method]
    count = [0]

    class Counting(original):  # type: ignore[misc, valid-type]
        def __init__(self, fun: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
            def counted(t: float, y: np.ndarray) -> Any:
                count[0] += 1
                return fun(t, y)

            super().__init__(counted, *args, **kwargs)

    simulation.SOLVERS[method] = Counting
    try:
        run(resolved, backend)
    finally:
        simulation.SOLVERS[method] = original
    return count[0]


def per_call(function: Callable[[], object], calls: int, repeat: int) -> float:
    """Median time of one call [µs]."""
    samples = []
    for _ in range(repeat):
        started = time.perf_counter()
        for _ in range(calls):
            function()
        samples.append((time.perf_counter() - started) / calls * 1e6)
    return statistics.median(samples)


def rhs_profile(resolved: ResolvedScenario, calls: int, repeat: int) -> dict[str, float]:
    """The parts of one right-hand side [µs] at a typical state, both paths."""
    plant, controller = resolved.plant(), resolved.controller()
    module, _ = load_kernel()
    loop = CompiledLoop(module, describe_loop(plant, controller))
    n = plant.n
    xp = plant.pack_state(resolved.q0, np.full(n, 0.1), np.full(n, 0.2))
    xc = controller.initial_state()
    x = np.concatenate((xp, xc))
    measurement = plant.measure(xp)
    voltage = controller.step(measurement, xc).voltage
    out = np.empty(x.size)

    def python_rhs() -> None:
        step = controller.step(plant.measure(xp), xc)
        plant.derivative(0.0, xp, step.voltage)

    return {
        "Python: measure (FK)": per_call(lambda: plant.measure(xp), calls, repeat),
        "Python: controller step": per_call(
            lambda: controller.step(measurement, xc), calls, repeat
        ),
        "Python: plant derivative (ABA)": per_call(
            lambda: plant.derivative(0.0, xp, voltage), calls, repeat
        ),
        "Python: whole right-hand side": per_call(python_rhs, calls, repeat),
        "compiled: controller step (timed in the kernel)": loop.step_seconds(measurement, xc, calls)
        * 1e6,
        "compiled: whole right-hand side (one call from Python)": per_call(
            lambda: loop.rhs(0.0, x, out), calls, repeat
        ),
    }


def main() -> int:  # noqa: PLR0915 (one table after the other)
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--check", action="store_true")
    parser.add_argument("--quick", action="store_true", help="a 2 × 10 any-arm sweep")
    parser.add_argument("--no-sweep", action="store_true", help="no any-arm sweep")
    args = parser.parse_args()

    started = time.perf_counter()
    _, build = load_kernel()
    if build.from_cache:
        print(f"kernel: loaded from the cache {build.library} in {build.load_seconds:.3f} s")
    else:
        print(f"kernel: compiled in this process in {build.compile_seconds:.1f} s")
    print(f"(first call {time.perf_counter() - started:.2f} s)\n")

    missed: list[str] = []
    print(
        "| run, 10 s | Python [s] | compiled [s] | Python × real time | compiled × real time "
        "| compiled / Python | goal |"
    )
    print("|---|---|---|---|---|---|---|")
    walls: dict[tuple[str, str], dict[str, float]] = {}
    for name in ("paper", "ur5", "panda"):
        for mode in ("continuous", "sampled"):
            resolved = scenario(name, mode)
            backend = run(resolved, "auto").record.backend
            if backend is None or backend.name != "compiled":
                raise SystemExit(f"{name} {mode}: not compiled ({backend})")
            functions: dict[str, Callable[[], object]] = {
                "python": lambda r=resolved: run(r, "python"),
                "compiled": lambda r=resolved: run(r, "compiled"),
            }
            if name == "paper" and mode == "continuous":
                functions["reference"] = paper_reference.simulate
            wall = interleaved(functions, args.repeat)
            walls[(name, mode)] = wall
            goal = GOALS[(name, mode)]
            factor = HORIZON / wall["compiled"]
            print(
                f"| {name} {mode} | {wall['python']:.3f} | {wall['compiled']:.4f} "
                f"| {HORIZON / wall['python']:.1f} | {factor:.0f} "
                f"| {wall['python'] / wall['compiled']:.1f} | ≥ {goal:.0f}× |"
            )
            if factor < goal:
                missed.append(f"{name} {mode}: {factor:.0f}× real time < {goal:.0f}×")

    paper = walls[("paper", "continuous")]
    reference_ratio = paper["reference"] / paper["compiled"]
    print(
        f"\nhand-written NumPy/SciPy reference (paper_reference.py), paper case 1, 10 s, LSODA "
        f"rtol 1e-8: {paper['reference']:.3f} s; Python path {paper['python']:.3f} s "
        f"({paper['reference'] / paper['python']:.2f}× faster than the reference), compiled "
        f"{paper['compiled']:.4f} s ({reference_ratio:.1f}× faster; goal ≥ {REFERENCE_GOAL:.0f}×)"
    )
    if reference_ratio < REFERENCE_GOAL:
        missed.append(f"reference: {reference_ratio:.1f}× < {REFERENCE_GOAL:.0f}×")

    print("\n## Where one right-hand side goes [µs] (median)\n")
    print("| part | paper | panda |")
    print("|---|---|---|")
    profiles = {
        name: rhs_profile(scenario(name, "continuous"), args.steps // 4, args.repeat)
        for name in ("paper", "panda")
    }
    for part in profiles["paper"]:
        print(f"| {part} | {profiles['paper'][part]:.2f} | {profiles['panda'][part]:.2f} |")
    update = profiles["panda"]["compiled: controller step (timed in the kernel)"]
    if update > UPDATE_GOAL:
        missed.append(f"SP-ID update, Panda: {update:.2f} µs > {UPDATE_GOAL:.0f} µs")

    print("\n## Right-hand sides per continuous run, and wall time per right-hand side\n")
    print("| run | evaluations | Python [µs per rhs] | compiled [µs per rhs] |")
    print("|---|---|---|---|")
    for name in ("paper", "panda"):
        resolved = scenario(name, "continuous")
        counts = {b: counted_evaluations(resolved, b) for b in ("python", "compiled")}
        wall = walls[(name, "continuous")]
        print(
            f"| {name} | {counts['python']} / {counts['compiled']} "
            f"| {wall['python'] / counts['python'] * 1e6:.1f} "
            f"| {wall['compiled'] / counts['compiled'] * 1e6:.1f} |"
        )

    print("\n## The any-arm default run, whole call, and the any-arm sweep\n")
    lines, more = any_arm_rows(args.repeat)
    print("\n".join(lines))
    missed += more
    if not args.no_sweep:
        lines, more = arm_sweep(2 if args.quick else 10, 10 if args.quick else 100)
        print("\n" + "\n".join(lines))
        missed += more

    if missed:
        print("\nmissed: " + "; ".join(missed))
    return 1 if (args.check and missed) else 0


if __name__ == "__main__":
    raise SystemExit(main())
