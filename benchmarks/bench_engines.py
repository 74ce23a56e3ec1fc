"""The MuJoCo engine against the Pinocchio plant: wall time, and the controllers on each effect.

Usage::

    .venv/bin/python benchmarks/bench_engines.py [--repeats 5] [--speed-only | --study-only]
        [--arms paper ur5] [--seeds 0 1] [--horizon 3]

**Speed.** The same sampled-mode run (1 kHz controller) of the paper's case 1 and of
``configs/panda.yaml``, on the compiled Pinocchio sampled path (``simulation.backend:
compiled``) and on MuJoCo (the Python loop around ``mj_step``, 0.1 ms RK4 steps), in this one
process: the median of ``--repeats`` simulation wall times (``result.wall_time``, the loop
only; building the scenario is not timed) and the ratio MuJoCo / compiled.

**Study.** For each arm and seed, the default rules (``rled_control.design.from_arm``, ±20 %
kinematic and ±30 % actuator errors, a reachable target as in ``tests/test_builder.py``, sampled
mode) build an SP-ID scenario, and ``rled_control.compare`` runs SP-ID and its baselines (the
``compared`` registry) on: the Pinocchio plant, MuJoCo without effects, and MuJoCo with each
unmodelled effect on, sized from the arm's own motors (rules in :func:`effects_for`). Prints
reached, settling time and peak current per controller and plant.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rled_control.analysis.comparison import compare  # noqa: E402
from rled_control.design.from_arm import scenario_from_arm, start_configuration  # noqa: E402
from rled_control.design.motors import RATED_CURRENT  # noqa: E402
from rled_control.scenario import Scenario  # noqa: E402
from rled_control.scenario.engine import with_engine  # noqa: E402
from rled_control.scenario.running import simulate  # noqa: E402
from tests.arms import load_arm  # noqa: E402
from tests.test_builder import reachable_target  # noqa: E402

SPEED_CASES = {"paper case 1": "paper_case1.yaml", "panda": "panda.yaml"}


def _config_data(file: str, horizon: float) -> dict[str, Any]:
    path = ROOT / "configs" / file
    data = Scenario.from_yaml_text(path.read_text(), base_dir=path.parent).model_dump(mode="json")
    data["simulation"]["mode"] = "sampled"
    data["horizon"] = horizon
    return data


def _median_wall(data: dict[str, Any], repeats: int) -> tuple[float, str]:
    scenario = Scenario.from_dict(data)
    walls, backend = [], ""
    for _ in range(repeats):
        result = simulate(scenario, progress=False)
        walls.append(float(result.wall_time))
        backend = result.record.backend.name if result.record.backend else "?"
    return statistics.median(walls), backend


def speed(repeats: int, horizon: float) -> None:
    """Print the wall-time table (module docstring)."""
    print(f"\n## Speed: {horizon:g} s sampled at 1 kHz, median of {repeats}\n")
    print("| case | Pinocchio compiled [s] | MuJoCo [s] | MuJoCo / compiled |")
    print("|---|---|---|---|")
    for name, file in SPEED_CASES.items():
        data = _config_data(file, horizon)
        pinocchio = copy.deepcopy(data)
        pinocchio["simulation"]["backend"] = "compiled"
        simulate(Scenario.from_dict(pinocchio), progress=False)  # the kernel built and loaded
        compiled, _ = _median_wall(pinocchio, repeats)
        mujoco, _ = _median_wall(with_engine(data, "mujoco"), repeats)
        print(f"| {name} | {compiled:.4f} | {mujoco:.4f} | {mujoco / compiled:.1f} |")


def effects_for(scenario: Scenario, arm: Any, q0: np.ndarray) -> dict[str, dict[str, Any]]:
    """Each unmodelled effect sized from the scenario's motors (per joint).

    * cogging: amplitude 2 % of the rated torque K_N I_rated, 8 periods a turn;
    * thermal: 50 K steady rise at the rated current (R_th = 50 / (R I_rated²)), a 1 s
      thermal time constant, copper's coefficient (R +20 % at that rise);
    * LuGre: breakaway 3 % and Coulomb 2 % of the rated torque, bristles deflecting 0.1 mrad
      at breakaway, Stribeck velocity 0.05 rad/s;
    * armature: a rotor whose reflected inertia is 20 % of the joint's own M_kk(q0), gear 1.
    """
    motors = scenario.actuators
    rated = np.asarray(motors.K_N, dtype=float) * RATED_CURRENT
    resistance = np.asarray(motors.R, dtype=float)
    thermal_resistance = 50.0 / (resistance * RATED_CURRENT**2)
    static = 0.03 * rated
    return {
        "cogging": {"cogging": {"amplitude": (0.02 * rated).tolist(), "poles": 8}},
        "thermal": {
            "thermal": {
                "resistance": thermal_resistance.tolist(),
                "capacitance": (1.0 / thermal_resistance).tolist(),
            }
        },
        "lugre": {
            "lugre": {
                "stiffness": (static / 1e-4).tolist(),
                "coulomb": (0.02 * rated).tolist(),
                "static": static.tolist(),
                "stribeck": 0.05,
            }
        },
        "armature": {"armature": (0.2 * np.diag(arm.mass_matrix(q0))).tolist()},
    }


def study(arms: list[str], seeds: list[int], horizon: float) -> None:
    """Print the controllers-by-plant table (module docstring)."""
    print(f"\n## Study: horizon at most {horizon:g} s, sampled at 1 kHz\n")
    print("| arm | seed | plant | controller | reached | settling [s] | peak abs(I) [A] |")
    print("|---|---|---|---|---|---|---|")
    tally: dict[tuple[str, str], list[Any]] = {}
    for name in arms:
        arm = load_arm(name)
        q0 = start_configuration(arm)
        target = reachable_target(arm, q0)
        for seed in seeds:
            built = scenario_from_arm(
                arm,
                target.tolist(),
                q0=q0.tolist(),
                kinematic_error=0.2,
                actuator_error=0.3,
                seed=seed,
                mode="sampled",
                name=f"{name}_seed{seed}",
            )
            data = built.model_dump(mode="json")
            data["horizon"] = min(float(data["horizon"]), horizon)
            plants: dict[str, dict[str, Any]] = {"pinocchio": data}
            mujoco = with_engine(data, "mujoco")
            plants["mujoco"] = mujoco
            for effect, values in effects_for(built, arm, q0).items():
                changed = copy.deepcopy(mujoco)
                changed["plant"]["effects"] = values
                plants[f"mujoco+{effect}"] = changed
            for plant, plant_data in plants.items():
                found = compare(Scenario.from_dict(plant_data))
                for entry in found.entries:
                    m = entry.metrics
                    reached = "-" if m is None else ("yes" if m.reached else f"no ({m.reason})")
                    settling = (
                        "-" if m is None or m.settling_time is None else f"{m.settling_time:.3g}"
                    )
                    peak = "-" if m is None else f"{m.peak_current:.3g}"
                    print(
                        f"| {name} | {seed} | {plant} | {entry.controller} | {reached} | "
                        f"{settling} | {peak} |",
                        flush=True,
                    )
                    tally.setdefault((plant, entry.controller), []).append(m)
    print("\n| plant | controller | reached | median settling [s] | median peak abs(I) [A] |")
    print("|---|---|---|---|---|")
    for (plant, controller), metrics in tally.items():
        done = [m for m in metrics if m is not None]
        reached = sum(m.reached for m in done)
        settling = [m.settling_time for m in done if m.settling_time is not None]
        median_settling = f"{statistics.median(settling):.3g}" if settling else "-"
        peak = f"{statistics.median(m.peak_current for m in done):.3g}" if done else "-"
        print(f"| {plant} | {controller} | {reached}/{len(metrics)} | {median_settling} | {peak} |")


def main(argv: list[str] | None = None) -> int:
    """Run the speed table and the study (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--speed-horizon", type=float, default=2.0)
    parser.add_argument("--arms", nargs="+", default=["paper", "ur5"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--horizon", type=float, default=3.0)
    parser.add_argument("--speed-only", action="store_true")
    parser.add_argument("--study-only", action="store_true")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    if not args.study_only:
        speed(args.repeats, args.speed_horizon)
    if not args.speed_only:
        study(args.arms, args.seeds, args.horizon)
    print(f"\n(total {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
