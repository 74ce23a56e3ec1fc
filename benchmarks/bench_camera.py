"""Regulation with a real camera: settling time and final error against frame rate and latency.

Usage::

    .venv/bin/python benchmarks/bench_camera.py [--horizon 20] [--rates 250 125 60 30 15 4]
        [--latencies 0 10 30 60 100 300 500 700 1000] [--gamma 0] [--hold] [--jitter-seeds 5]

The paper's case 1 (``configs/paper_case1.yaml``) in sampled-data mode at 1 kHz, X from a
:class:`~rled_control.plant.camera.Camera` of the given rate [Hz] and latency [ms], jitter 0. Each
cell is ``settling time [s] / final ‖e‖ [mm]``: the settling time is the first time after
which ‖e‖ stays within 1 mm until the horizon (``—`` if it never does), ``div`` marks a run
that diverged. ``--gamma`` adds the composite kinematic term (Γ, DESIGN.md section 5) and a
second table of the final believed-tip error ‖h(q, θ̂_J) − X‖ [mm]; ``--hold`` holds the
frames instead of the camera's default forward prediction. ``--jitter-seeds N`` adds, for
30 Hz and 33 ms, the spread over N seeds of a 10 ms jitter. The runs are deterministic: one run per
cell (the wall time is not the point here).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.errors import SimulationDivergedError  # noqa: E402
from rled_control.plant.camera import Camera  # noqa: E402
from rled_control.scenario import ResolvedScenario, load_scenario  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TOLERANCE = 1e-3  # [m] settling band


@dataclasses.dataclass(frozen=True)
class Outcome:
    """One run: settling time [s] (None: never), final ‖e‖ and ‖ε‖ [m], divergence."""

    settling: float | None
    final_error: float
    final_believed_error: float
    diverged: bool


def run(resolved: ResolvedScenario, camera: Camera | None, gamma: float, horizon: float) -> Outcome:
    """Paper case 1, sampled at 1 kHz, with this camera and Γ."""
    gains = dataclasses.replace(resolved.controller_settings.gains, Gamma=gamma)
    controller = resolved.controller().with_gains(gains)
    settings = dataclasses.replace(
        resolved.simulation, mode="sampled", sample_rate=1000.0, output_rate=100.0, camera=camera
    )
    try:
        result = run_closed_loop(
            resolved.plant(), controller, resolved.q0, horizon, settings, progress=False
        )
    except SimulationDivergedError:
        return Outcome(None, float("nan"), float("nan"), True)
    believed = controller.prediction_error_many(result.X, result.q, result.theta_J)
    return Outcome(
        result.settling_time(TOLERANCE),
        float(result.error_norm[-1]),
        float(np.linalg.norm(believed[-1])),
        False,
    )


def cell(outcome: Outcome) -> str:
    """``settling / final`` as the table shows it."""
    if outcome.diverged:
        return "div"
    settle = "—" if outcome.settling is None else f"{outcome.settling:.2f}"
    return f"{settle} / {outcome.final_error * 1e3:.3g}"


def main() -> int:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=float, default=20.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[250, 125, 60, 30, 15, 4])
    parser.add_argument(
        "--latencies", type=float, nargs="+", default=[0, 10, 30, 60, 100, 300, 500, 700, 1000]
    )
    parser.add_argument("--gamma", type=float, default=0.0)
    parser.add_argument("--hold", action="store_true")
    parser.add_argument("--jitter-seeds", type=int, default=0)
    args = parser.parse_args()

    resolved = load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()
    started = time.perf_counter()
    mode = "hold" if args.hold else "predict"
    print(
        f"# paper case 1, sampled 1 kHz, {args.horizon:g} s, camera {mode}, Γ = {args.gamma:g} "
        f"({time.strftime('%Y-%m-%d')})\n"
    )
    reference = run(resolved, None, args.gamma, args.horizon)
    print(f"without camera: {cell(reference)}  (settling [s] / final ‖e‖ [mm])\n")
    outcomes: dict[tuple[float, float], Outcome] = {}
    header = "| rate [Hz] \\ latency [ms] | " + " | ".join(f"{x:g}" for x in args.latencies)
    print(header + " |")
    print("|---" * (len(args.latencies) + 1) + "|")
    for rate in args.rates:
        row = []
        for latency in args.latencies:
            outcome = run(
                resolved,
                Camera(rate, latency * 1e-3, predict=not args.hold),
                args.gamma,
                args.horizon,
            )
            outcomes[(rate, latency)] = outcome
            row.append(cell(outcome))
        print(f"| {rate:g} | " + " | ".join(row) + " |", flush=True)
    if args.gamma > 0.0:
        print("\nfinal believed-tip error ‖h(q, θ̂_J) − X‖ [mm]\n")
        print(header + " |")
        print("|---" * (len(args.latencies) + 1) + "|")
        for rate in args.rates:
            values = [outcomes[(rate, latency)] for latency in args.latencies]
            text = ["div" if o.diverged else f"{o.final_believed_error * 1e3:.3g}" for o in values]
            print(f"| {rate:g} | " + " | ".join(text) + " |")
    if args.jitter_seeds > 0:
        runs = [
            run(
                resolved,
                Camera(30.0, 0.033, jitter=0.01, seed=s, predict=not args.hold),
                args.gamma,
                args.horizon,
            )
            for s in range(args.jitter_seeds)
        ]
        settle = [o.settling for o in runs if o.settling is not None]
        final = [o.final_error * 1e3 for o in runs if not o.diverged]
        print(
            f"\n30 Hz, 33 ms + jitter U[0, 10 ms), {args.jitter_seeds} seeds: settling "
            f"median {np.median(settle):.2f} s (max {max(settle):.2f}), final ‖e‖ median "
            f"{np.median(final):.3g} mm (max {max(final):.3g}), settled {len(settle)}/{len(runs)}"
        )
    print(f"\n(wall time {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
