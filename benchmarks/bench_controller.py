"""Wall time of the paper's runs and of one SP-ID controller update.

Usage::

    .venv/bin/python benchmarks/bench_controller.py [--repeat 5] [--steps 20000] [--check]

Prints the median wall time of each paper case (10 s horizon) in continuous time (LSODA,
rtol 1e-8) and with a 1 kHz sampled-data controller, and the median time of one
``SPIDController.step`` for the paper arm (n = 2, m = 2, l = 3) and a Panda (n = 7, m = 3).
Goals: a paper run at least 20x faster than real time (<= 0.5 s), one update <= 50 us for
7 DOF. ``--check`` exits with status 1 when a goal is missed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.controllers import SPIDBounds, SPIDController, SPIDEstimates  # noqa: E402
from rled_control.integration.settings import SimulationSettings  # noqa: E402
from rled_control.kinematics import KinematicRegressor  # noqa: E402
from rled_control.plant.rled_plant import Measurement  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402
from tests import spid_setup as paper  # noqa: E402
from tests.arms import load_arm  # noqa: E402

RUN_GOAL = 0.5  # [s] wall time of a 10 s paper run
STEP_GOAL = 50e-6  # [s] one controller update, 7 DOF


def time_runs(case: int, mode: str, repeat: int) -> tuple[float, float]:
    """Median wall time [s] of a 10 s paper run, and its final error [m]."""
    plant = paper.plant()
    q0 = paper.initial_joints()
    times = []
    error = float("nan")
    for _ in range(repeat):
        controller = paper.controller(case)
        start = time.perf_counter()
        settings = SimulationSettings(mode=mode)
        result = run_closed_loop(plant, controller, q0, paper.HORIZON, settings, progress=False)
        times.append(time.perf_counter() - start)
        error = float(result.error_norm[-1])
    return statistics.median(times), error


def panda_controller() -> tuple[SPIDController, Measurement, np.ndarray]:
    """A Panda (tip panda_hand_tcp, fingers locked) with made-up estimates, and a state."""
    arm = load_arm("panda")
    regressor = KinematicRegressor(arm)
    nominal = regressor.theta_nominal
    spread = 0.3 * np.abs(nominal) + 0.05
    n = arm.n
    controller = SPIDController(
        regressor,
        arm.position(np.full(n, 0.2)),
        paper.gains(),
        SPIDEstimates(nominal * 1.1, 5.0, 1.0, 2.0, 3.0, 5.0),
        SPIDBounds(nominal - spread, nominal + spread),
    )
    q = np.linspace(-0.5, 0.5, n)
    measurement = Measurement(arm.position(q), q, np.full(n, 0.1), np.full(n, 0.5))
    return controller, measurement, controller.initial_state()


def time_step(
    controller: SPIDController, measurement: Measurement, state: np.ndarray, steps: int
) -> float:
    """Median over 7 batches of the time [s] of one controller.step."""
    step = controller.step
    batch = max(1, steps // 7)
    samples = []
    for _ in range(7):
        start = time.perf_counter()
        for _ in range(batch):
            step(measurement, state)
        samples.append((time.perf_counter() - start) / batch)
    return statistics.median(samples)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per paper case and mode")
    parser.add_argument("--steps", type=int, default=20000, help="controller updates timed")
    parser.add_argument("--check", action="store_true", help="exit 1 when a goal is missed")
    args = parser.parse_args(argv)

    missed = []
    print(
        f"{'paper run (10 s)':<34}{'median wall [s]':>16}{'x real time':>13}{'|e(10 s)| [mm]':>16}"
    )
    for case in (1, 2):
        for mode in ("continuous", "sampled"):
            wall, error = time_runs(case, mode, args.repeat)
            label = f"case {case}, {mode}" + (" 1 kHz" if mode == "sampled" else " LSODA")
            print(f"{label:<34}{wall:>16.3f}{paper.HORIZON / wall:>13.1f}{error * 1e3:>16.4f}")
            if wall > RUN_GOAL:
                missed.append(f"{label}: {wall:.3f} s > {RUN_GOAL} s")

    paper_controller = paper.controller(1)
    plant = paper.plant()
    state = plant.pack_state(paper.initial_joints(), np.array([0.1, -0.2]), np.array([1.0, 2.0]))
    rows = [
        (
            "paper arm (n=2, m=2, l=3)",
            paper_controller,
            plant.measure(state),
            paper_controller.initial_state(),
        ),
        ("panda (n=7, m=3, l=7)", *panda_controller()),
    ]
    print(f"\n{'controller.step':<34}{'median [us]':>16}")
    for label, controller, measurement, xc in rows:
        seconds = time_step(controller, measurement, xc, args.steps)
        print(f"{label:<34}{seconds * 1e6:>16.2f}")
        if controller.n >= 7 and seconds > STEP_GOAL:
            missed.append(f"{label}: {seconds * 1e6:.1f} us > {STEP_GOAL * 1e6:.0f} us")

    if missed:
        print("\ngoals missed:\n  " + "\n  ".join(missed))
    return 1 if (missed and args.check) else 0


if __name__ == "__main__":
    raise SystemExit(main())
