"""θ̂_K by the paper's (13) against the complete law (13c) on a held-out any-arm sample.

Usage::

    .venv/bin/python benchmarks/bench_torque_adaptation.py [--workers 1] [--draws-from 300]
        [--targets 2] [--seeds 2] [--arms NAME ...] [--json FILE]

Issue 22, item 2 (docs/DESIGN.md section 11): the law whose Lyapunov argument has no missing
term, ``torque_adaptation: complete`` (13c), compared with the paper's (13) on arms, targets
and seeds drawn as :mod:`bench_generalization` draws them (its arm list, its loader and its
target/start draw in the middle half of each joint range are reused, not copied; ±20 %
kinematic and ±30 % actuator error), from the default start. Each scenario is what
``rled_control.scenario_from_arm`` builds by the default rules (the composite term on, the
default horizon, continuous time), run twice: once as built (``paper``) and once with
``controller.torque_adaptation`` set to ``complete``. Both run on the Python path
(``simulation.backend: python``; the compiled kernel refuses (13c)), so that the two columns
differ in the θ̂_K law only.

The default ``--draws-from 300`` is a sample no rule was chosen on (the rules were worked out
on draws 0-2; 100 and 200 are the held-out samples of ``benchmarks/README.md``).

It prints one row per law and one per (arm, law): runs, runs within 1 mm at the end and from
then on (``reached``), median and worst settling time (1 mm; over the runs that settle),
median final ‖e‖, and the peak current per unit of the rating (max over the run and the
joints of |I_j| / rating_j), and the median final ‖θ̂_K − K_N‖ / ‖K_N‖.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_generalization as generalization  # noqa: E402

#: The arms of the table: UR5 and Panda (6-7 revolute joints), Unitree Z1, TALOS's arm, SO-101,
#: TriFinger's finger (3 joints) and a generated 4-joint chain with a prismatic joint.
ARMS = ("ur5", "panda", "z1", "talos_arm", "so101", "finger_edu", "generated4")
#: The θ̂_K laws compared (``controller.torque_adaptation``).
LAWS = ("paper", "complete")
TOLERANCE = generalization.TOLERANCE  # [m]


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """One scenario under one θ̂_K law."""
    warnings.simplefilter("ignore")
    from rled_control.design.from_arm import scenario_from_arm
    from rled_control.errors import RLEDControlError, SimulationDivergedError
    from rled_control.results.summary import summarize
    from rled_control.scenario import simulate

    row: dict[str, Any] = {key: task[key] for key in ("arm", "target", "seed", "law")}
    try:
        arm = generalization._load(task["spec"])
        draw = np.random.default_rng(1000 + task["target"])
        target = arm.position(generalization._middle(arm, draw))
        scenario = scenario_from_arm(
            arm,
            target,
            kinematic_error=generalization.KINEMATIC_ERROR,
            actuator_error=generalization.ACTUATOR_ERROR,
            seed=task["seed"],
            example_robot_data=task["spec"].get("name"),
        )
        controller = scenario.controller.model_copy(update={"torque_adaptation": task["law"]})
        simulation = scenario.simulation.model_copy(update={"backend": "python"})
        scenario = scenario.model_copy(update={"controller": controller, "simulation": simulation})
        clock = time.perf_counter()
        try:
            result = simulate(scenario, progress=False)
        except SimulationDivergedError as error:
            result = error.result
        row["wall"] = time.perf_counter() - clock
        summary = summarize(result, TOLERANCE).to_dict()
        rating = result.record.actuators.rated_current
        torque_constant = np.asarray(result.record.actuators.torque_constant, dtype=float)
        theta_K = np.asarray(result.theta_K[-1], dtype=float)
        row.update(
            horizon=float(scenario.horizon),
            settle=summary["settling_time"],
            reached=bool(summary["reached"]),
            reason=summary["reason"],
            final=summary["final_error_norm"],
            current=(
                float(np.max(np.abs(result.I) / np.asarray(rating))) if rating is not None else None
            ),
            theta_K_error=float(
                np.linalg.norm(theta_K - torque_constant) / np.linalg.norm(torque_constant)
            ),
        )
    except RLEDControlError as error:
        row.update(reason=f"error: {error}"[:200], reached=False)
    return row


def tasks(args: argparse.Namespace, folder: Path) -> list[dict[str, Any]]:
    """Every (arm, target, seed, law) of the study, the arms from bench_generalization."""
    namespace = argparse.Namespace(quick=False, draws_from=args.draws_from, urdf=None)
    specs = {task["arm"]: task["spec"] for task in generalization.tasks(namespace, folder)}
    missing = [arm for arm in args.arms if arm not in specs]
    if missing:
        raise SystemExit(f"unknown arms {missing}; bench_generalization has {sorted(specs)}")
    return [
        {"arm": arm, "spec": specs[arm], "target": target, "seed": seed, "law": law}
        for arm in args.arms
        for target in range(args.draws_from, args.draws_from + args.targets)
        for seed in range(1 + args.draws_from, 1 + args.draws_from + args.seeds)
        for law in LAWS
    ]


def _row(name: str, rows: list[dict[str, Any]]) -> str:
    settled = [r["settle"] for r in rows if r.get("settle") is not None]
    finals = [r["final"] for r in rows if r.get("final") is not None]
    currents = [r["current"] for r in rows if r.get("current") is not None]
    drifts = [r["theta_K_error"] for r in rows if r.get("theta_K_error") is not None]
    misses = sorted({r["reason"] for r in rows if not r.get("reached")})
    cells = [
        name,
        str(len(rows)),
        str(sum(1 for r in rows if r.get("reached"))),
        f"{statistics.median(settled):.2f} / {max(settled):.2f}" if settled else "-",
        f"{1e3 * statistics.median(finals):.3g}" if finals else "-",
        f"{max(currents):.2f}" if currents else "-",
        f"{statistics.median(drifts):.2f}" if drifts else "-",
        ", ".join(misses) or "-",
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| θ̂_K law | runs | reached (1 mm) | settling median / worst [s] | median final ‖e‖ [mm] "
    "| peak current ÷ rating | median final ‖θ̂_K − K_N‖/‖K_N‖ | misses (reason) |\n"
    "|" + "---|" * 8
)


def main() -> None:
    """Run the study and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--arms", nargs="+", default=list(ARMS))
    parser.add_argument("--targets", type=int, default=2, help="targets per arm")
    parser.add_argument("--seeds", type=int, default=2, help="estimate seeds per target")
    parser.add_argument(
        "--draws-from", type=int, default=300, help="first target draw and seed offset"
    )
    parser.add_argument("--json", type=Path, help="also write every run's row here")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        work = tasks(args, Path(folder))
        clock = time.perf_counter()
        rows = []
        with ProcessPoolExecutor(args.workers) as pool:
            for row in pool.map(run_one, work):
                rows.append(row)
                print(
                    f"{len(rows)}/{len(work)} {row['arm']} {row['law']}: {row.get('reason')} "
                    f"{row.get('wall', 0.0):.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
        total = time.perf_counter() - clock
    print(HEADER)
    for law in LAWS:
        print(_row(f"**{law}**", [r for r in rows if r["law"] == law]))
    for arm in dict.fromkeys(r["arm"] for r in rows):
        for law in LAWS:
            print(_row(f"{arm}, {law}", [r for r in rows if r["arm"] == arm and r["law"] == law]))
    paired = {}
    for r in rows:
        paired.setdefault((r["arm"], r["target"], r["seed"]), {})[r["law"]] = r
    both = [p for p in paired.values() if all(p[law].get("settle") is not None for law in LAWS)]
    if both:
        shifts = [p["complete"]["settle"] - p["paper"]["settle"] for p in both]
        print(
            f"\nsettling time, complete − paper, over the {len(both)} scenarios both settle: "
            f"median {statistics.median(shifts):+.2f} s, range {min(shifts):+.2f} … "
            f"{max(shifts):+.2f} s"
        )
    print(f"{len(rows)} runs in {total / 60:.1f} min with {args.workers} workers")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
