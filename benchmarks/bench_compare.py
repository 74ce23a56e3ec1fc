"""The baselines' rules on a seeded sample of arms: does every controller run, and how do they do?

Usage::

    .venv/bin/python benchmarks/bench_compare.py [--seeds 0 1] [--arms ur3 ur5 ...]

For each arm and seed, the default rules of ``rled_control.design.from_arm`` build an SP-ID scenario
(±20 % kinematic, ±30 % actuator errors, a target 0.3-0.45 m from the start as in
``tests/test_builder.py``), and ``rled_control.compare`` runs the four controllers on it,
each baseline with the gains its rule derives (the PI loop at SP-ID's current-loop bandwidth,
the oracle's stiffest well-damped K_p). Prints one row per run, then per controller: how many
runs reached 1 mm, the median settling time, and the median peak current and electrical
energy relative to SP-ID's on the same scenario.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.analysis.comparison import CONTROLLERS, compare  # noqa: E402
from rled_control.design.from_arm import scenario_from_arm, start_configuration  # noqa: E402
from tests.arms import load_arm  # noqa: E402
from tests.test_builder import reachable_target  # noqa: E402

ARMS = ("paper", "ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="+", default=list(ARMS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    args = parser.parse_args(argv)
    rows = []
    print("| arm | seed | controller | reached | why | settling [s] | peak |I| [A] | energy [J] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.arms:
        arm = load_arm(name)
        target = reachable_target(arm, start_configuration(arm))
        for seed in args.seeds:
            scenario = scenario_from_arm(
                arm,
                target.tolist(),
                kinematic_error=0.2,
                actuator_error=0.3,
                seed=seed,
                name=f"{name}_seed{seed}",
            )
            started = time.perf_counter()
            found = compare(scenario)
            wall = time.perf_counter() - started
            for entry in found.entries:
                m = entry.metrics
                if m is None:
                    print(f"| {name} | {seed} | {entry.controller} | no | {entry.stopped} | | | |")
                    continue
                settle = "never" if m.settling_time is None else f"{m.settling_time:.2f}"
                print(
                    f"| {name} | {seed} | {entry.controller} | {'yes' if m.reached else 'no'} | "
                    f"{m.reason} | {settle} | {m.peak_current:.3g} | {m.electrical_energy:.4g} |"
                )
                rows.append((name, seed, entry.controller, m))
            print(f"<!-- {name} seed {seed}: {wall:.1f} s wall for the four runs -->", flush=True)
    print()
    print(
        "| controller | reached | median settling [s] | median peak |I| / SP-ID's "
        "| median energy / SP-ID's |"
    )
    print("|---|---|---|---|---|")
    spid = {(arm, seed): m for arm, seed, controller, m in rows if controller == "spid"}
    for controller in CONTROLLERS:
        mine = [(arm, seed, m) for arm, seed, c, m in rows if c == controller]
        reached = sum(m.reached for _, _, m in mine)
        settles = [m.settling_time for _, _, m in mine if m.settling_time is not None]
        current = [m.peak_current / spid[(a, s)].peak_current for a, s, m in mine]
        energy = [m.electrical_energy / spid[(a, s)].electrical_energy for a, s, m in mine]
        median = f"{statistics.median(settles):.2f}" if settles else "-"
        print(
            f"| {controller} | {reached} of {len(mine)} | {median} | "
            f"{float(np.median(current)):.2f} | {float(np.median(energy)):.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
