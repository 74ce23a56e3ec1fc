"""Per-run overhead outside the integrator: where a run's time goes besides the closed loop.

Usage::

    .venv/bin/python benchmarks/bench_overhead.py [--repeat 5]

For the any-arm default run (``scenario_from_arm`` then ``simulate``: Panda and UR5, ±20 %
kinematic and ±30 % actuator errors, 10 s) and the paper's case 1, prints the median wall
time [ms] of each part, measured in one process as a sweep's worker meets them: every repeat
on a freshly loaded arm (a sweep resolves its arm for every run), after one warm-up run.
Parts: building the scenario by the default rules (start search with its collision sample,
regressor, gain rules), the start search alone, resolving the scenario, writing the
record's YAML, choosing the backend (kernel load, description and self-test), the whole
``simulate`` call, the summary without and with the self-collision check.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rled_control as rc  # noqa: E402
from rled_control.compiled.selection import choose_backend  # noqa: E402
from rled_control.design.from_arm import start_candidates, start_configuration  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TIPS = {"panda": "panda_hand_tcp", "ur5": "tool0"}
OFFSET = (0.1, -0.1, 0.1)  # [m] the target from the start's tip


def median_ms(function: Callable[[], Any], repeat: int) -> float:
    """Median wall time [ms] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return 1e3 * statistics.median(times)


def arm_of(name: str) -> rc.ArmModel:
    """A freshly loaded arm."""
    return rc.ArmModel.from_example_robot_data(name, tip=TIPS[name])


def scenario_of(name: str) -> rc.Scenario:
    """The row's scenario: the paper's case 1, or an arm's default-rule scenario."""
    if name == "paper":
        return rc.load_scenario(REPO / "configs" / "paper_case1.yaml")
    arm = arm_of(name)
    target = arm.position(start_configuration(arm)) + OFFSET
    return rc.scenario_from_arm(
        arm,
        target,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=0,
        horizon=10.0,
        example_robot_data=name,
    )


def parts(name: str, repeat: int) -> dict[str, float]:
    """The median time [ms] of each part for one row."""
    scenario = scenario_of(name)
    resolved = scenario.resolve()
    result = rc.simulate(resolved, progress=False)  # warm-up (kernel, regressor, caches)
    figures: dict[str, float] = {}
    if name != "paper":
        figures["scenario_from_arm (start search, rules)"] = median_ms(
            lambda: scenario_of(name), repeat
        )
        figures["start search alone (collision sample, σ_min)"] = median_ms(
            lambda: start_candidates(arm_of(name)), repeat
        )
    else:
        figures["load_scenario (validated: resolved once)"] = median_ms(
            lambda: rc.load_scenario(REPO / "configs" / "paper_case1.yaml"), repeat
        )
    figures["resolve (arm, regressor, reach IK, controller)"] = median_ms(scenario.resolve, repeat)
    figures["record's YAML (to_yaml)"] = median_ms(scenario.to_yaml, repeat)
    figures["backend (kernel load, describe, self-test)"] = median_ms(
        lambda: choose_backend(resolved.plant(), resolved.controller(), resolved.simulation),
        repeat,
    )
    figures["simulate(resolved), whole call"] = median_ms(
        lambda: rc.simulate(resolved, progress=False), repeat
    )
    figures["simulate(scenario), whole call"] = median_ms(
        lambda: rc.simulate(scenario, progress=False), repeat
    )
    figures["summary"] = median_ms(lambda: rc.summarize(result), repeat)
    figures["summary with collisions, fresh arm"] = median_ms(
        lambda: rc.summarize(
            result, collisions=True, arm=arm_of(name) if name != "paper" else None
        ),
        repeat,
    )
    return figures


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--rows", nargs="+", default=["panda", "ur5", "paper"])
    args = parser.parse_args()
    table = {name: parts(name, args.repeat) for name in args.rows}
    names = list(dict.fromkeys(key for figures in table.values() for key in figures))
    print(f"median of {args.repeat} [ms]\n")
    print("| part | " + " | ".join(args.rows) + " |")
    print("|---|" + "---|" * len(args.rows))
    for key in names:
        cells = [f"{table[row][key]:.1f}" if key in table[row] else "" for row in args.rows]
        print(f"| {key} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
