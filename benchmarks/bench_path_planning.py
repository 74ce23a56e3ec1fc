"""Path planning on the believed model: planning time, and how many paths were straight or planned.

Usage::

    python benchmarks/bench_path_planning.py [--targets 20] [--seed 0] [--spread 0.2]
        [--json FILE]

For each arm (Panda and UR5 from example-robot-data, with collision meshes; a planar 3-link
arm with collision cylinders, :func:`rled_control.arm.synthetic.planar_arm_urdf`; a generated
4-joint chain without collision geometry, :func:`rled_control.arm.synthetic.serial_arm_urdf`)
it draws ``--targets`` pairs (a start, a target) from one seeded generator: the start uniform
in the joint limits less ``--spread`` (20 %) of each range and free of self-collision, the
target the believed tip h(q, θ̂) at another such configuration, θ̂ the URDF's lengths. It plans each
(:func:`rled_control.design.path_planning.plan_path`, seed 0, default budget) on one thread
and prints, per arm and overall, the median and 95th percentile planning time and the counts
of straight, planned and refused plans (with the refusals' reasons).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")


def arms(folder: Path) -> dict[str, Any]:
    from rled_control import ArmModel
    from rled_control.arm.synthetic import planar_arm_urdf, serial_arm_urdf
    from rled_control.errors import InertiaWarning

    planar = folder / "planar3.urdf"
    planar.write_text(planar_arm_urdf())
    chain = folder / "generated4.urdf"
    chain.write_text(serial_arm_urdf(4, seed=11))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        return {
            "panda": ArmModel.from_example_robot_data("panda", "panda_hand_tcp"),
            "ur5": ArmModel.from_example_robot_data("ur5", "tool0"),
            "planar3": ArmModel.from_urdf(planar, "tip", task_axes="xy"),
            "generated4": ArmModel.from_urdf(chain, "tip"),
        }


def draws(
    arm: Any, count: int, rng: np.random.Generator, spread: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q0, q_target) pairs, both ``spread`` of each range inside the limits, collision-free."""
    from rled_control.arm.collision import SelfCollisionChecker

    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    margin = spread * (upper - lower)
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    while len(pairs) < count:
        q = rng.uniform(lower + margin, upper - margin, size=(2, arm.n))
        if checker.available and not all(checker.collision_free(q)):
            continue
        pairs.append((q[0], q[1]))
    return pairs


def main() -> None:
    from rled_control.design.path_planning import plan_path
    from rled_control.errors import PathPlanningError
    from rled_control.kinematics import KinematicRegressor

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--spread", type=float, default=0.2, help="draws this share of each range inside"
    )
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as folder:
        for name, arm in arms(Path(folder)).items():
            regressor = KinematicRegressor(arm)
            theta = regressor.theta_nominal
            rng = np.random.default_rng(args.seed)
            for index, (q0, q_target) in enumerate(draws(arm, args.targets, rng, args.spread)):
                target = regressor.position(q_target, theta)
                row: dict[str, Any] = {"arm": name, "index": index, "q0": q0.tolist()}
                row["target"] = target.tolist()
                try:
                    plan = plan_path(arm, regressor, theta, q0, target, seed=0)
                except PathPlanningError as error:
                    row.update(kind="refused", reason=error.reason, message=str(error))
                    row["time"] = float("nan")
                else:
                    row.update(kind=plan.kind, time=plan.planning_time, T=plan.end_time)
                    row["waypoints"] = len(plan.waypoints)
                rows.append(row)
    print(
        f"{'arm':<12}{'runs':>6}{'median s':>10}{'p95 s':>8}{'straight':>10}"
        f"{'planned':>9}{'refused':>9}  reasons"
    )
    for name in [*dict.fromkeys(r["arm"] for r in rows), "all"]:
        group = [r for r in rows if name in ("all", r["arm"])]
        times = np.array([r["time"] for r in group if r["kind"] != "refused"])
        kinds = Counter(r["kind"] for r in group)
        reasons = Counter(r["reason"] for r in group if r["kind"] == "refused")
        median = float(np.median(times)) if times.size else float("nan")
        p95 = float(np.percentile(times, 95)) if times.size else float("nan")
        print(
            f"{name:<12}{len(group):>6}{median:>10.3f}{p95:>8.3f}{kinds['straight']:>10}"
            f"{kinds['planned']:>9}{kinds['refused']:>9}  {dict(reasons)}"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
