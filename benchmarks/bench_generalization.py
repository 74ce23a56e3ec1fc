"""Generalisation of the default rules: many arms, targets, starts and seeds, one table.

Usage::

    .venv/bin/python benchmarks/bench_generalization.py [--quick] [--workers 2]
        [--urdf PATH:TIP[:AXES] ...] [--json FILE] [--no-path] [--velocity-shaping]

For every fixed-base arm that example-robot-data's loader gives (:data:`ROBOTS`), generated
serial chains (:func:`rled_control.arm.synthetic.serial_arm_urdf`, seeds the tests never use) and
any ``--urdf`` given, it draws targets as the tip of random configurations in the middle half
of each joint range (25-75 %; ±π where a joint has no limit), and runs each from the default
start and from a random given start (also in the middle half), with three seeds of ±20 %
kinematic and ±30 % actuator error, exactly as ``rled-control run --robot ... --target ...``
(``--q0`` for the given starts) would: the default rules, the default horizon, continuous
time, and the path planned on the believed model (``--no-path``: without it, the builder
before the path, for a before/after table).

It prints, per arm and overall: runs, the median move, the fraction within 1 mm by the end of
the default horizon and by 10 s, the median and worst settling time, the reasons of the runs
that missed, joint-limit excursions (beyond a limit by more than 1 mrad), stop contacts,
self-collisions (and starts in collision; given starts drawn in self-collision are drawn
again, :func:`given_start`, and counted: "given starts redrawn"), the largest voltage per
unit of the supply, the largest current per unit of the rating, the path kinds (straight /
planned / none), the
planning time (median / worst), the plans refused (by reason: they count as misses too), the
time to build the scenario (median / worst: the start search and the plan) and the wall time
of the simulation (median, worst, worst/median).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import sys
import tempfile
import time
import warnings
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: example-robot-data arms with a fixed base and their tips (name -> (tip, task axes))
ROBOTS: dict[str, tuple[str, str]] = {
    "ur3": ("tool0", "xyz"),
    "ur3_limited": ("tool0", "xyz"),
    "ur3_gripper": ("tool0", "xyz"),
    "ur5": ("tool0", "xyz"),
    "ur5_limited": ("tool0", "xyz"),
    "ur5_gripper": ("tool0", "xyz"),
    "ur10": ("tool0", "xyz"),
    "ur10_limited": ("tool0", "xyz"),
    "panda": ("panda_hand_tcp", "xyz"),
    "panda_collision": ("panda_hand_tcp", "xyz"),
    "kinova": ("j2s6s200_end_effector", "xyz"),
    "xarm7": ("link_eef", "xyz"),
    "z1": ("gripperStator", "xyz"),
    "bravo7_no_ee": ("end_effector_ball", "xyz"),
    "bravo7_gripper": ("force_torque_sensor", "xyz"),
    "talos_arm": ("gripper_left_motor_double_link", "xyz"),
    "tiago_no_hand": ("wrist_ft_tool_link", "xyz"),
    "baxter": ("right_gripper", "xyz"),
    "so100": ("jaw", "xyz"),
    "so101": ("gripper_frame_link", "xyz"),
    "finger_edu": ("finger_tip_link", "xyz"),
    "double_pendulum": ("link2", "yz"),
    "asr_twodof": ("Tip", "xy"),
}
#: generated chains: (joints, seed, prismatic joints, rpy offsets)
GENERATED: tuple[tuple[int, int, tuple[int, ...], bool], ...] = (
    (3, 101, (), True),
    (4, 102, (2,), True),
    (5, 103, (), True),
    (6, 104, (3,), False),
    (7, 105, (), True),
)
KINEMATIC_ERROR = 0.2
ACTUATOR_ERROR = 0.3
SEEDS = (1, 2, 3)
TOLERANCE = 1e-3  # [m]
TIME_LIMIT = 600  # [s] of wall time per run, a safety net beside the solver's stall budget
#: Draws of a given start at most: a draw in self-collision is drawn again (the issue's goal
#: reads "from a collision-free start"; a user's q0 in collision is refused by design).
GIVEN_DRAWS = 20


class _Timeout(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout()


def _load(spec: dict[str, Any]) -> Any:
    from rled_control.arm.model import ArmModel

    if spec["kind"] == "robot":
        return ArmModel.from_example_robot_data(
            spec["name"], tip=spec["tip"], task_axes=spec["axes"]
        )
    return ArmModel.from_urdf(spec["path"], tip=spec["tip"], task_axes=spec["axes"])


def _middle(arm: Any, rng: np.random.Generator) -> np.ndarray:
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    return rng.uniform(lower + 0.25 * (upper - lower), upper - 0.25 * (upper - lower))


def given_start(arm: Any, target: int) -> tuple[np.ndarray, int]:
    """The given start of target draw ``target``, and how many draws in collision it skipped.

    Drawn in the middle half (seeded by the target draw), drawn again from the same generator
    while it is in self-collision (the always-colliding pairs left out, as the planner does),
    :data:`GIVEN_DRAWS` draws at most (the last is kept, and refused, when all collide). An arm
    without collision geometry keeps its first draw.
    """
    from rled_control.arm.collision import SelfCollisionChecker

    rng = np.random.default_rng(5000 + target)
    q0 = _middle(arm, rng)
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    if not checker.available:
        return q0, 0
    redrawn = 0
    while redrawn < GIVEN_DRAWS - 1 and checker.collides(q0):
        q0, redrawn = _middle(arm, rng), redrawn + 1
    return q0, redrawn


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """One run: the default rules on ``task``'s arm, target, start and seed."""
    warnings.simplefilter("ignore")
    signal.signal(signal.SIGALRM, _alarm)
    from rled_control.design.from_arm import scenario_from_arm
    from rled_control.errors import PathPlanningError, RLEDControlError, SimulationDivergedError
    from rled_control.results.summary import summarize
    from rled_control.scenario import simulate

    row: dict[str, Any] = {key: task[key] for key in ("arm", "target", "start", "seed")}
    try:
        arm = _load(task["spec"])
        target = arm.position(_middle(arm, np.random.default_rng(1000 + task["target"])))
        q0 = None
        if task["start"] == "given":
            q0, row["redrawn"] = given_start(arm, task["target"])
        built = time.perf_counter()
        try:
            scenario = scenario_from_arm(
                arm,
                target,
                q0=q0,
                kinematic_error=KINEMATIC_ERROR,
                actuator_error=ACTUATOR_ERROR,
                seed=task["seed"],
                example_robot_data=task["spec"].get("name"),
                path=task["path"],
                velocity_shaping=task.get("shaping", False),
            )
        except PathPlanningError as refusal:
            row.update(
                reason=f"refused {refusal.reason}",
                refusal=refusal.reason,
                reached=False,
                within10=False,
                build=time.perf_counter() - built,
                detail=str(refusal)[:300],
            )
            return row
        row["build"] = time.perf_counter() - built
        start = np.asarray(scenario.initial_state.q0)
        row["move"] = float(np.linalg.norm(arm.position(start) - target))
        row["horizon"] = float(scenario.horizon)
        signal.alarm(TIME_LIMIT)
        clock = time.perf_counter()
        try:
            result = simulate(scenario, progress=False)
        except SimulationDivergedError as error:
            result = error.result
        finally:
            signal.alarm(0)
        row["wall"] = time.perf_counter() - clock
        summary = summarize(result, TOLERANCE, collisions=True).to_dict()
        settling = summary["settling_time"]
        row.update(
            settle=settling,
            reached=bool(summary["reached"]),
            within10=settling is not None and settling <= 10.0,
            reason=summary["reason"],
            final=summary["final_error_norm"],
            excursion=max(summary["joint_limit_violations"].values(), default=0.0),
            stops=list(summary["stop_contact"]),
            collision=summary.get("self_collision"),
            path_kind=summary["path_kind"],
            planning=summary["planning_time"],
        )
        limit = result.record.actuators.voltage_limit
        row["voltage"] = (
            float(np.max(np.abs(result.u) / np.asarray(limit))) if limit is not None else None
        )
        rating = result.record.actuators.rated_current
        row["current"] = (
            float(np.max(np.abs(result.I) / np.asarray(rating))) if rating is not None else None
        )
        from rled_control.arm.collision import CollisionCheckUnavailableError, SelfCollisionChecker

        try:
            checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
            row["start_collides"] = bool(checker.in_collision(start))
        except CollisionCheckUnavailableError:
            row["start_collides"] = None
    except _Timeout:
        row.update(reason="timeout", reached=False, within10=False, wall=float(TIME_LIMIT))
    except RLEDControlError as error:
        row.update(reason=f"error: {error}"[:200], reached=False, within10=False)
    return row


def tasks(args: argparse.Namespace, folder: Path) -> list[dict[str, Any]]:
    """Every (arm, target, start, seed) of the study."""
    from rled_control.arm.synthetic import serial_arm_urdf

    specs: dict[str, dict[str, Any]] = {}
    for name, (tip, axes) in ROBOTS.items():
        specs[name] = {"kind": "robot", "name": name, "tip": tip, "axes": axes}
    for joints, seed, prismatic, rpy in GENERATED:
        path = folder / f"generated{joints}_{seed}.urdf"
        path.write_text(serial_arm_urdf(joints, seed=seed, prismatic=prismatic, rpy_offsets=rpy))
        specs[f"generated{joints}"] = {
            "kind": "urdf",
            "path": str(path),
            "tip": "tip",
            "axes": "xyz",
        }
    for text in args.urdf or ():
        parts = text.split(":")
        path, tip = parts[0], parts[1]
        axes = parts[2] if len(parts) > 2 else "xyz"
        specs[Path(path).stem] = {"kind": "urdf", "path": path, "tip": tip, "axes": axes}
    targets = 1 if args.quick else 3
    seeds = [seed + args.draws_from for seed in (SEEDS[:1] if args.quick else SEEDS)]
    return [
        {
            "arm": arm,
            "spec": spec,
            "target": target,
            "start": start,
            "seed": seed,
            "path": not args.no_path,
            "shaping": args.velocity_shaping,
        }
        for arm, spec in specs.items()
        for target in range(args.draws_from, args.draws_from + targets)
        for start in ("default", "given")
        for seed in seeds
    ]


def _share(rows: list[dict[str, Any]], key: str) -> str:
    return f"{sum(1 for r in rows if r.get(key)) / len(rows):.0%}" if rows else "-"


def _row(name: str, rows: list[dict[str, Any]]) -> str:
    settled = [r["settle"] for r in rows if r.get("settle") is not None]
    walls = [r["wall"] for r in rows if "wall" in r]
    misses = Counter(r["reason"] for r in rows if not r.get("reached"))
    voltages = [r["voltage"] for r in rows if r.get("voltage") is not None]
    currents = [r["current"] for r in rows if r.get("current") is not None]
    moves = [r["move"] for r in rows if "move" in r]
    kinds = Counter(r["path_kind"] for r in rows if "path_kind" in r)
    planning = [r["planning"] for r in rows if r.get("planning") is not None]
    refusals = Counter(r["refusal"] for r in rows if "refusal" in r)
    builds = [r["build"] for r in rows if "build" in r]
    median_wall = statistics.median(walls) if walls else float("nan")
    cells = [
        name,
        str(len(rows)),
        f"{statistics.median(moves):.2f}" if moves else "-",
        _share(rows, "reached"),
        _share(rows, "within10"),
        f"{statistics.median(settled):.1f} / {max(settled):.1f}" if settled else "-",
        ", ".join(f"{k} {v}" for k, v in misses.most_common()) or "-",
        str(sum(1 for r in rows if r.get("excursion", 0.0) > 1e-3)),
        str(sum(1 for r in rows if r.get("stops"))),
        str(sum(1 for r in rows if isinstance(r.get("collision"), dict))),
        str(sum(1 for r in rows if r.get("start_collides"))),
        str(sum(1 for r in rows if r.get("redrawn"))),
        f"{max(voltages):.2f}" if voltages else "-",
        f"{max(currents):.1f}" if currents else "-",
        " / ".join(str(kinds.get(kind, 0)) for kind in ("straight", "planned", "none")),
        f"{statistics.median(planning):.3f} / {max(planning):.3f}" if planning else "-",
        ", ".join(f"{k} {v}" for k, v in refusals.most_common()) or "-",
        f"{statistics.median(builds):.2f} / {max(builds):.2f}" if builds else "-",
        f"{median_wall:.1f} / {max(walls):.1f} / {max(walls) / median_wall:.1f}" if walls else "-",
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| arm | runs | median move [m] | within 1 mm in the default horizon | within 1 mm by 10 s "
    "| settling median / worst [s] | misses (reason) | limit excursions | stop contacts "
    "| self-collisions | starts in collision | given starts redrawn | max |u|/supply "
    "| max |I|/rating "
    "| path straight / planned / none | planning median / worst [s] | refused (reason) "
    "| build median / worst [s] | wall median / worst / worst÷median [s] |\n"
    "|" + "---|" * 19
)


def main() -> None:
    """Run the study and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one target and one seed per arm")
    parser.add_argument("--workers", type=int, default=max(1, min(2, os.cpu_count() or 1)))
    parser.add_argument("--urdf", action="append", help="extra arm PATH:TIP[:AXES]")
    parser.add_argument("--arms", nargs="+", help="only these arms (names as in the table)")
    parser.add_argument("--json", type=Path, help="also write every run's row here")
    parser.add_argument(
        "--velocity-shaping",
        action="store_true",
        help="add the metric-shaped velocity reference (rled-control run --velocity-shaping)",
    )
    parser.add_argument(
        "--no-path",
        action="store_true",
        help="the builder without the planned path (rled-control run --no-path): the 'before'",
    )
    parser.add_argument(
        "--draws-from",
        type=int,
        default=0,
        help="first target/start draw and seed offset (another sample: e.g. 100)",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        work = tasks(args, Path(folder))
        if args.arms:
            work = [task for task in work if task["arm"] in args.arms]
        clock = time.perf_counter()
        rows = []
        with ProcessPoolExecutor(args.workers) as pool:
            for row in pool.map(run_one, work):
                rows.append(row)
                print(
                    f"{len(rows)}/{len(work)} {row['arm']} {row['start']}: {row.get('reason')}",
                    file=sys.stderr,
                    flush=True,
                )
        total = time.perf_counter() - clock
    print(HEADER)
    for arm in dict.fromkeys(row["arm"] for row in rows):
        print(_row(arm, [row for row in rows if row["arm"] == arm]))
    print(_row("**all**", rows))
    big = [row for row in rows if row.get("move", 0.0) >= 1.0]
    print(_row("**moves ≥ 1 m**", big) if big else "")
    for kind in ("default", "given"):
        print(_row(f"**{kind} start**", [row for row in rows if row["start"] == kind]))
    print(f"\n{len(rows)} runs in {total / 60:.1f} min with {args.workers} workers")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
