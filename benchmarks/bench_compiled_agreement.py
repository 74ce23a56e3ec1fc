"""The compiled closed loop against the Python path on a seeded sample of arms (issue 12).

Usage::

    nice .venv/bin/python benchmarks/bench_compiled_agreement.py [--seeds 0 1] [--horizon 2]

Each arm of the sample, with the default rules of ``rled_control.design.from_arm`` (±20 % kinematic
and ±30 % actuator errors, the composite term, the joint-limit barrier and the stops as the
rules set them), runs ``--horizon`` seconds on both paths, sampled-data at 1 kHz and in
continuous time (at the scenario's tolerances and at rtol 1e-11, atol 1e-13). The table gives
the largest difference of the recorded series (q, q̇, I, I_d, u, X and the estimates),
relative to each series' peak, and whether the run used the kernel (or why not); beside each,
the Python path against itself with q(0) moved up by one ulp: how much this run amplifies a
round-off difference (the solver's step decisions, contacts with the stops, projections,
a lightly damped loop). The last line counts the compiled runs beyond both 1e-12 and 10 ×
that sensitivity. The sample
holds the example-robot-data arms of ``bench_compare.py`` and generated chains with prismatic
joints and rotated joint origins (``rled_control.arm.synthetic.serial_arm_urdf``), none of which
the kernel was written against.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.arm.synthetic import serial_arm_urdf  # noqa: E402
from rled_control.design.from_arm import scenario_from_arm, start_configuration  # noqa: E402
from rled_control.errors import SimulationDivergedError  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402
from tests.arms import load_arm  # noqa: E402
from tests.test_builder import reachable_target  # noqa: E402

ARMS = ("paper", "ur5", "panda", "xarm7", "z1", "kinova")
SERIES = ("q", "qd", "I", "I_d", "u", "X", "theta_J", "theta_K", "theta_L", "theta_KE")


def difference(a: object, b: object) -> float:
    """Largest relative difference of the two records' series (inf when shapes differ)."""
    worst = 0.0
    for name in SERIES:
        first, second = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        if first.shape != second.shape:
            return float("inf")
        scale = max(float(np.max(np.abs(first), initial=0.0)), 1e-300)
        worst = max(worst, float(np.max(np.abs(first - second), initial=0.0)) / scale)
    return worst


def simulate(resolved: Any, horizon: float, backend: str, bump: bool, **changes: Any) -> Any:
    """One run (its partial record when it stops early); ``bump`` moves q(0) up one ulp."""
    settings = dataclasses.replace(resolved.simulation, backend=backend, **changes)
    q0 = np.asarray(resolved.q0, dtype=float)
    try:
        return run_closed_loop(
            resolved.plant(),
            resolved.controller(),
            np.nextafter(q0, np.inf) if bump else q0,
            horizon,
            settings,
            progress=False,
        )
    except SimulationDivergedError as error:
        return error.result


def within(python: Any, compiled: Any, bumped: Any) -> bool:
    """Whether the compiled run is as close to the Python run as round-off can tell.

    That is: within 1e-12, or within 10 × the distance of the Python run with q(0) moved
    by one ulp (the amplification of round-off by the solver and the loop itself); or,
    when a run stopped early, it ends where the bumped one ends (both or neither stopped).
    """
    if python.t.size != compiled.t.size or python.t.size != bumped.t.size:
        return compiled.t.size == bumped.t.size or compiled.t.size == python.t.size
    gap = difference(python, compiled)
    return gap <= 1e-12 or gap <= 10.0 * difference(python, bumped)


def compared(reference: Any, other: Any) -> str:
    """The difference as a table cell (or where the two stopped, when one stopped early)."""
    if reference.t.size != other.t.size:
        return f"ends {reference.t[-1]:.2f} s / {other.t[-1]:.2f} s"
    return f"{difference(reference, other):.1e}"


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--horizon", type=float, default=2.0)
    args = parser.parse_args()
    print(
        "| arm | n | seed | composite | barrier | stops | path | sampled | q(0) + 1 ulp "
        "| continuous | q(0) + 1 ulp | continuous, rtol 1e-11 | q(0) + 1 ulp |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    beyond = []
    with tempfile.TemporaryDirectory() as folder:
        arms: list[tuple[str, ArmModel]] = [(name, load_arm(name)) for name in ARMS]
        for n, prismatic in ((4, (2,)), (6, (1, 4))):
            path = Path(folder) / f"chain{n}.urdf"
            path.write_text(serial_arm_urdf(n, seed=3, prismatic=prismatic, rpy_offsets=True))
            arms.append((f"chain{n}", ArmModel.from_urdf(path, tip="tip", task_axes="xyz")))
        for name, arm in arms:
            target = reachable_target(arm, start_configuration(arm))
            for seed in args.seeds:
                resolved = scenario_from_arm(
                    arm,
                    target.tolist(),
                    kinematic_error=0.2,
                    actuator_error=0.3,
                    seed=seed,
                    horizon=args.horizon,
                ).resolve()
                controller, plant = resolved.controller(), resolved.plant()
                cells = []
                used = ""
                for changes in (
                    {"mode": "sampled"},
                    {"mode": "continuous"},
                    {"mode": "continuous", "rtol": 1e-11, "atol": 1e-13},
                ):
                    python = simulate(resolved, args.horizon, "python", False, **changes)
                    other = simulate(resolved, args.horizon, "auto", False, **changes)
                    backend = other.record.backend
                    used = "compiled" if backend.name == "compiled" else backend.reason
                    bumped = simulate(resolved, args.horizon, "python", True, **changes)
                    cells += [compared(python, other), compared(python, bumped)]
                    if used == "compiled" and not within(python, other, bumped):
                        beyond.append(f"{name} seed {seed} {changes}")
                print(
                    f"| {name} | {plant.n} | {seed} | {controller.desired_current_law.composite} "
                    f"| {controller.limit_avoidance is not None} | {plant.stops is not None} "
                    f"| {used} | " + " | ".join(cells) + " |",
                    flush=True,
                )
    print(
        "\ncompiled runs whose difference from the Python run exceeds both 1e-12 and 10 × the "
        f"Python path's own one-ulp sensitivity: {len(beyond)}"
        + "".join(f"\n  {b}" for b in beyond)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
