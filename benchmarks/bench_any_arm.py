"""Speed on any arm: one table for the paper's robot, UR5, Panda and generated chains.

Usage::

    .venv/bin/python benchmarks/bench_any_arm.py [--repeat 3] [--joints 2 4 7 10 14 20]

Prints, as medians of ``--repeat`` runs on this machine:

* one SP-ID controller update [µs] for the paper's robot, UR5 and Panda;
* the wall time of a 10 s regulation and its real-time factor, continuous time (LSODA) and
  1 kHz sampled-data, for the same three (UR5 and Panda by the default rules of
  :mod:`rled_control.design.from_arm`, with ±20 % kinematic and ±30 % actuator errors);
* the regressor's cold build and one ``Y`` / ``jacobian`` evaluation for Panda;
* on generated chains (:func:`rled_control.arm.synthetic.serial_arm_urdf`) of 2 to 20 joints: the
  regressor build, one controller update, and the continuous-time closed loop's wall time per
  simulated second (2 s regulations over 0.1 m), with the growth exponent from 7 to 20 joints
  (log-log slope; 2 means quadratic). Ratios are measured in the same run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.arm.synthetic import serial_arm_urdf  # noqa: E402
from rled_control.design.from_arm import scenario_from_arm, start_configuration  # noqa: E402
from rled_control.kinematics import KinematicRegressor  # noqa: E402
from rled_control.scenario import ResolvedScenario, load_scenario, simulate  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
HORIZON = 10.0  # [s]


def median_time(function: Callable[[], object], repeat: int) -> float:
    """Median wall time [s] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def step_time(resolved: ResolvedScenario, steps: int = 2000) -> float:
    """Median time [µs] of one controller update at the scenario's start, over 5 batches."""
    from rled_control.plant.rled_plant import RLEDPlant

    plant: RLEDPlant = resolved.plant()
    controller = resolved.controller()
    state = plant.pack_state(resolved.q0, np.full(plant.n, 0.1), np.full(plant.n, 0.2))
    measurement = plant.measure(state)
    controller_state = controller.initial_state()
    batches = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(steps):
            controller.step(measurement, controller_state)
        batches.append((time.perf_counter() - start) / steps * 1e6)
    return statistics.median(batches)


def reachable_target(arm: ArmModel, q0: np.ndarray, distance: float, seed: int = 4) -> np.ndarray:
    """The tip position of a nearby configuration 0.8-1.2 × ``distance`` from h(q0)."""
    rng = np.random.default_rng(seed)
    x0 = arm.position(q0)
    for _ in range(5000):
        q = np.clip(q0 + rng.uniform(-0.8, 0.8, arm.n), arm.lower_limits, arm.upper_limits)
        gap = float(np.linalg.norm(arm.position(q) - x0))
        if 0.8 * distance <= gap <= 1.2 * distance:
            return arm.position(q)
    raise RuntimeError(f"no configuration {distance} m from the start found")


def arm_scenario(
    arm: ArmModel, mode: str, horizon: float, distance: float = 0.3
) -> ResolvedScenario:
    """A default-rule scenario with ±20 % kinematic and ±30 % actuator errors."""
    q0 = start_configuration(arm)
    target = reachable_target(arm, q0, distance)
    scenario = scenario_from_arm(
        arm,
        target,
        q0=q0,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=0,
        horizon=horizon,
        mode=mode,
    )
    return scenario.resolve()


def paper_scenario(mode: str) -> ResolvedScenario:
    """The paper's case 1, in the given simulation mode."""
    scenario = load_scenario(REPO / "configs" / "paper_case1.yaml")
    simulation = scenario.simulation.model_copy(update={"mode": mode})
    return scenario.model_copy(update={"simulation": simulation}).resolve()


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--joints", type=int, nargs="+", default=[2, 4, 7, 10, 14, 20])
    args = parser.parse_args()

    print(f"# rled-control benchmark, {time.strftime('%Y-%m-%d')}, median of {args.repeat}\n")
    print(
        "| arm | n | controller update [µs] | 10 s continuous [s] | × real time | "
        "10 s sampled 1 kHz [s] | × real time | final ‖e‖ sampled [mm] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    arms: dict[str, Callable[[str], ResolvedScenario]] = {
        "paper": paper_scenario,
        "ur5": lambda mode: arm_scenario(
            ArmModel.from_example_robot_data("ur5", tip="tool0"), mode, HORIZON
        ),
        "panda": lambda mode: arm_scenario(
            ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp"), mode, HORIZON
        ),
    }
    for name, build in arms.items():
        continuous = build("continuous")
        sampled = build("sampled")
        update = step_time(continuous)
        wall_continuous = median_time(
            lambda resolved=continuous: simulate(resolved, progress=False), args.repeat
        )
        final: list[float] = []

        def run_sampled(resolved: ResolvedScenario = sampled, out: list[float] = final) -> None:
            out.append(float(simulate(resolved, progress=False).error_norm[-1]))

        wall_sampled = median_time(run_sampled, args.repeat)
        horizon = continuous.scenario.horizon
        print(
            f"| {name} | {continuous.arm.n} | {update:.1f} | {wall_continuous:.2f} | "
            f"{horizon / wall_continuous:.1f} | {wall_sampled:.2f} | "
            f"{horizon / wall_sampled:.1f} | "
            f"{1e3 * final[-1]:.3f} |"
        )

    panda = ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp")
    with tempfile.TemporaryDirectory() as cache:
        build_time = median_time(
            lambda: KinematicRegressor(panda, cache_dir=Path(cache) / str(time.perf_counter())),
            args.repeat,
        )
        regressor = KinematicRegressor(panda, cache_dir=Path(cache) / "kept")
    q, qd = np.full(panda.n, 0.3), np.full(panda.n, 0.1)
    theta = regressor.theta_nominal
    calls = 20000
    y_time = median_time(lambda: [regressor.Y(q, qd) for _ in range(calls)], 5) / calls * 1e6
    j_time = (
        median_time(lambda: [regressor.jacobian(q, theta) for _ in range(calls)], 5) / calls * 1e6
    )
    print(
        f"\nPanda regressor ({regressor.backend} backend): build {build_time:.2f} s "
        f"(in-process, sympy imported), Y {y_time:.2f} µs, jacobian {j_time:.2f} µs\n"
    )

    print(
        "| joints | l | regressor build [s] | controller update [µs] | "
        "continuous wall per simulated s [s] | vs 7 joints |"
    )
    print("|---|---|---|---|---|---|")
    costs: dict[int, float] = {}
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for n in args.joints:
            path = Path(folder) / f"serial_{n}.urdf"
            path.write_text(serial_arm_urdf(n, seed=1))
            # two joints (about z, then y) cannot reach a 3-D neighbourhood: regulate x and z
            arm = ArmModel.from_urdf(path, tip="tip", task_axes="xyz" if n >= 3 else "xz")
            start = time.perf_counter()
            KinematicRegressor(arm, cache_dir=Path(folder) / f"cache{n}")
            build = time.perf_counter() - start
            # continuous time: on long chains the velocity loop eig(M⁻¹ K_v/Λ) reaches 10⁴ 1/s,
            # beyond a 1 kHz sampled-data controller (see benchmarks/README.md)
            resolved = arm_scenario(arm, "continuous", 2.0, distance=0.1)
            update = step_time(resolved, steps=500)
            wall = median_time(
                lambda resolved=resolved: simulate(resolved, progress=False), args.repeat
            )
            costs[n] = wall / resolved.scenario.horizon
            rows.append((n, resolved.regressor.l, build, update))
    base = costs.get(7)
    for n, parameters, build, update in rows:
        ratio = f"{costs[n] / base:.2f}" if base else "-"
        print(f"| {n} | {parameters} | {build:.2f} | {update:.1f} | {costs[n]:.3f} | {ratio} |")
    if 7 in costs and 20 in costs:
        exponent = math.log(costs[20] / costs[7]) / math.log(20 / 7)
        print(
            f"\ngrowth of the cost per simulated second from 7 to 20 joints: n^{exponent:.2f} "
            "(goal: at most n^2)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
