"""Does the metric-shaped velocity reference (DESIGN.md section 13) help? A seeded sample.

Arms: Panda, UR5, Kinova, the generated 5- and 6-joint chains of ``bench_generalization.py``
and SO-101; targets and given starts from draws ``--draws-from`` … (default 40, 41: below the
held-out draws ≥ 300 of ``bench_generalization.py``), from the default start and from a given
start, one seed (±20 % kinematic, ±30 % actuator error); the any-arm builder's scenario (with
its planned path), then the same scenario with each ``velocity_shaping`` variant of
:data:`VARIANTS` (rled_control.design.velocity_shaping's rules, ν and ω̄ varied). Each run lasts
max(the builder's horizon, 10 s); reported: within 1 mm by the builder's horizon, by 10 s, and
the tail rate −d ln‖e‖/dt over 3 mm > ‖e‖ > 0.1 mm after T* (the weakest direction's rate
near the goal), median over the runs that reach 0.1 mm.

    PYTHONPATH=. python benchmarks/bench_velocity_shaping.py --workers 2 --json rows.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_generalization import (  # noqa: E402
    ACTUATOR_ERROR,
    GENERATED,
    KINEMATIC_ERROR,
    ROBOTS,
    TOLERANCE,
    _load,
    _middle,
)

ARMS = ("panda", "ur5", "kinova", "generated5", "generated6", "so101")
#: name -> (ν, ω̄ / ‖joint_speeds‖) or None (off)
VARIANTS: dict[str, tuple[float, float] | None] = {
    "off": None,
    "nu1": (1.0, math.inf),
    "nu1_gov": (1.0, 1.0),
    "nu0.5_gov": (0.5, 1.0),
}


def run_one(task: dict[str, Any]) -> list[dict[str, Any]]:
    """The builder's scenario for ``task``, run with every variant."""
    warnings.simplefilter("ignore")
    import yaml

    from rled_control.design.from_arm import scenario_from_arm
    from rled_control.design.velocity_shaping import velocity_shaping_section
    from rled_control.errors import RLEDControlError, SimulationDivergedError
    from rled_control.results.summary import summarize
    from rled_control.scenario import Scenario, simulate

    arm = _load(task["spec"])
    target = arm.position(_middle(arm, np.random.default_rng(1000 + task["target"])))
    q0 = (
        _middle(arm, np.random.default_rng(5000 + task["target"]))
        if task["start"] == "given"
        else None
    )
    base = {key: task[key] for key in ("arm", "target", "start", "seed")}
    try:
        scenario = scenario_from_arm(
            arm,
            target,
            q0=q0,
            kinematic_error=KINEMATIC_ERROR,
            actuator_error=ACTUATOR_ERROR,
            seed=task["seed"],
            example_robot_data=task["spec"].get("name"),
        )
    except RLEDControlError as error:
        return [{**base, "variant": name, "reason": f"refused: {error}"[:120]} for name in VARIANTS]
    resolved = scenario.resolve()
    path = scenario.controller.reference_path  # type: ignore[union-attr]
    goal = np.asarray(path.goal if path is not None and path.goal is not None else resolved.q0)
    end = 0.0 if path is None else float(path.knots.times[-1])
    theta = resolved.controller_settings.estimates.theta_J  # type: ignore[union-attr]
    data = yaml.safe_load(scenario.to_yaml())
    horizon = float(data["horizon"])
    data["horizon"] = max(horizon, 10.0)
    rows = []
    for name, variant in VARIANTS.items():
        row = {**base, "variant": name, "horizon": horizon}
        data["controller"].pop("velocity_shaping", None)
        if variant is not None:
            data["controller"]["velocity_shaping"] = velocity_shaping_section(
                arm, resolved.regressor, theta, goal, nu=variant[0], speed_ratio=variant[1]
            )
        clock = time.perf_counter()
        try:
            result = simulate(Scenario.from_yaml_text(yaml.safe_dump(data)), progress=False)
        except SimulationDivergedError as error:
            result = error.result
        except RLEDControlError as error:
            rows.append({**row, "reason": f"error: {error}"[:120]})
            continue
        row["wall"] = time.perf_counter() - clock
        row["backend"] = result.record.backend.name if result.record.backend else None
        error_norm = np.linalg.norm(result.e, axis=1)
        outside = np.nonzero(error_norm > TOLERANCE)[0]
        settle = (
            0.0 if outside.size == 0 else float(result.t[min(outside[-1] + 1, len(result.t) - 1)])
        )
        reached = outside.size == 0 or outside[-1] + 1 < len(result.t)
        row["settle"] = settle if reached else None
        row["by_horizon"] = bool(reached and settle <= horizon)
        row["by10"] = bool(reached and settle <= 10.0)
        row["final"] = float(error_norm[-1])
        window = (result.t >= end) & (error_norm < 3e-3) & (error_norm > 1e-4)
        row["rate"] = (
            float(-np.polyfit(result.t[window], np.log(error_norm[window]), 1)[0])
            if np.count_nonzero(window) > 10 and error_norm[-1] < 1e-4
            else None
        )
        row["reason"] = summarize(result, TOLERANCE).to_dict()["reason"]
        rows.append(row)
    return rows


def main() -> None:
    """Run the sample, print the table (and the rows as JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--draws-from", type=int, default=40)
    parser.add_argument("--targets", type=int, default=2)
    parser.add_argument("--arms", nargs="+", default=list(ARMS))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.draws_from + args.targets > 300:
        parser.error("draws ≥ 300 are bench_generalization.py's held-out sample")
    from rled_control.arm.synthetic import serial_arm_urdf

    folder = Path("/tmp") / "bench_velocity_shaping"
    folder.mkdir(exist_ok=True)
    specs: dict[str, dict[str, Any]] = {}
    for name, (tip, axes) in ROBOTS.items():
        specs[name] = {"kind": "robot", "name": name, "tip": tip, "axes": axes}
    for joints, seed, prismatic, rpy in GENERATED:
        urdf = folder / f"generated{joints}_{seed}.urdf"
        urdf.write_text(serial_arm_urdf(joints, seed=seed, prismatic=prismatic, rpy_offsets=rpy))
        specs[f"generated{joints}"] = {
            "kind": "urdf",
            "path": str(urdf),
            "tip": "tip",
            "axes": "xyz",
        }
    tasks = [
        {
            "arm": arm,
            "spec": specs[arm],
            "target": target,
            "start": start,
            "seed": 1 + args.draws_from,
        }
        for arm in args.arms
        for target in range(args.draws_from, args.draws_from + args.targets)
        for start in ("default", "given")
    ]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(args.workers) as pool:
        for result in pool.map(run_one, tasks):
            rows.extend(result)
            print(
                json.dumps(result[0]["arm"]),
                [(r["variant"], r.get("settle"), r.get("rate")) for r in result],
                flush=True,
            )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(f"\n{'variant':<12} runs  by horizon  by 10 s  median tail rate [1/s]  reached 0.1 mm")
    for name in VARIANTS:
        chosen = [r for r in rows if r["variant"] == name]
        rates = [r["rate"] for r in chosen if r.get("rate") is not None]
        print(
            f"{name:<12} {len(chosen):>4}  {sum(bool(r.get('by_horizon')) for r in chosen):>10}"
            f"  {sum(bool(r.get('by10')) for r in chosen):>7}"
            f"  {np.median(rates) if rates else float('nan'):>22.3g}  {len(rates):>14}"
        )


if __name__ == "__main__":
    main()
