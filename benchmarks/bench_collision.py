"""Cost of the self-collision check (rled_control.arm.collision) on UR5, Panda and other arms.

Usage::

    .venv/bin/python benchmarks/bench_collision.py [--repeat 5] [--robots ur5 panda]

Prints, per arm, as medians of ``--repeat`` runs on this machine:

* the checker's cold build in a fresh process (load the arm, load the collision meshes,
  choose the pairs), and a further checker on the same arm (the meshes are kept by the arm);
* one check (:meth:`SelfCollisionChecker.collision_free`, stopping at the first colliding
  pair) over 1000 seeded configurations inside the joint limits, and on the collision-free
  ones only (every pair is tested there: the worst case);
* :meth:`SelfCollisionChecker.first_collision` on a 10 s, 1 kHz collision-free record (the
  worst case for it: every grid sample is checked), on the 100 Hz grid and at full
  resolution, with their ratio measured in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_any_arm import median_time  # noqa: E402

from rled_control.arm.collision import SelfCollisionChecker  # noqa: E402
from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.design.from_arm import start_configuration  # noqa: E402

TIPS = {"ur5": "tool0", "panda": "panda_hand_tcp", "kinova": "j2s6s200_end_effector"}
TIPS |= {"xarm7": "link_eef", "z1": "gripperStator", "ur10": "tool0"}
SAMPLES = 1000
RECORD_SECONDS, RECORD_RATE = 10.0, 1000.0  # [s], [Hz]

COLD = """
import time, warnings
warnings.simplefilter("ignore")
start = time.perf_counter()
from rled_control.arm.model import ArmModel
from rled_control.arm.collision import SelfCollisionChecker
imported = time.perf_counter()
arm = ArmModel.from_example_robot_data({name!r}, tip={tip!r})
loaded = time.perf_counter()
SelfCollisionChecker(arm)
built = time.perf_counter()
print(loaded - imported, built - loaded)
"""


def cold_build(name: str, repeat: int) -> tuple[float, float]:
    """Median (arm load, first checker) times [s] in fresh processes."""
    runs = []
    for _ in range(repeat):
        output = subprocess.run(
            [sys.executable, "-c", COLD.format(name=name, tip=TIPS[name])],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()
        runs.append((float(output[0]), float(output[1])))
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def free_record(arm: ArmModel, checker: SelfCollisionChecker) -> tuple[np.ndarray, np.ndarray]:
    """A 10 s, 1 kHz record around the default start (0.2 rad, 0.5 Hz swings), collision-free."""
    t = np.arange(0.0, RECORD_SECONDS + 0.5 / RECORD_RATE, 1.0 / RECORD_RATE)
    phases = np.arange(arm.n)
    q = start_configuration(arm) + 0.2 * np.sin(2 * np.pi * 0.5 * t[:, None] + phases)
    if checker.first_collision(t, q, grid_rate=None) is not None:
        raise RuntimeError(f"the record of {arm.urdf.robot_name} is not collision-free")
    return t, q


def row(name: str, repeat: int) -> str:
    """One table row for the example-robot-data arm ``name``."""
    load_seconds, cold_seconds = cold_build(name, repeat)
    arm = ArmModel.from_example_robot_data(name, tip=TIPS[name])
    SelfCollisionChecker(arm)
    warm_seconds = median_time(lambda: SelfCollisionChecker(arm), repeat)
    checker = SelfCollisionChecker(arm)
    rng = np.random.default_rng(0)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    sample = rng.uniform(lower, upper, size=(SAMPLES, arm.n))
    mask = checker.collision_free(sample)
    per_check = median_time(lambda: checker.collision_free(sample), repeat) / SAMPLES
    free = sample[mask]
    per_free = median_time(lambda: checker.collision_free(free), repeat) / len(free)
    t, q = free_record(arm, checker)
    grid = median_time(lambda: checker.first_collision(t, q), repeat)
    full = median_time(lambda: checker.first_collision(t, q, grid_rate=None), repeat)
    return (
        f"| {name} | {arm.n} | {len(checker.pairs)} | {load_seconds:.3f} | {cold_seconds:.3f} | "
        f"{warm_seconds * 1e3:.2f} | {per_check * 1e6:.0f} | {per_free * 1e6:.0f} | "
        f"{1 - mask.mean():.0%} | {grid:.3f} | {full:.3f} | {full / grid:.1f} |"
    )


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--robots", nargs="+", default=["ur5", "panda"], choices=sorted(TIPS))
    args = parser.parse_args()
    print(
        "| arm | n | link pairs | arm load [s] | first checker, cold [s] | further checker [ms] "
        "| one check [µs] | one check, free q [µs] | sample in collision "
        "| 10 s 1 kHz record, 100 Hz grid [s] | same, every sample [s] | ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.robots:
        print(row(name, args.repeat), flush=True)


if __name__ == "__main__":
    main()
