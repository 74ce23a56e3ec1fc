"""Peak memory of a run's record against the rule of :mod:`rled_control.results.record_size`.

Usage::

    .venv/bin/python benchmarks/bench_record_memory.py [--samples 50000 150000] [--cases paper ...]

Each case runs in a fresh child process per record length: resolve the scenario, note the
resident memory, run it (N output samples: a horizon of N / 20 kHz at a 20 kHz output rate,
and in sampled mode a 20 kHz controller), write ``result.npz`` and ``summary.json`` as
``rled-control run --no-figures`` does, and take the peak resident memory (``ru_maxrss``)
above the noted one. From the two lengths the table gives the growth per output sample (the
slope) and the part that does not grow (the intercept), against the rule's bytes per sample
and its fixed allowance, and the ratio of the rule's total to the measured peak at each
length. The rule was set on the paper's arm, UR5 and Panda (the configs); the generated
chains (:func:`rled_control.arm.synthetic.serial_arm_urdf`, 2 to 14 joints, one with a prismatic
joint and one with a single task axis) were not used to set it.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

REPO = Path(__file__).resolve().parents[1]
RATE = 20000.0  # [Hz] output rate (and controller rate in sampled mode)

#: case -> (source, how it was used)
CASES: dict[str, str] = {
    "paper": "set the rule",
    "ur5": "set the rule",
    "panda": "set the rule",
    "serial2-xz": "check",
    "serial3-z": "check",
    "serial4-prismatic": "check",
    "serial5": "check",
    "serial10": "check",
    "serial14": "check",
}


def _resident_bytes() -> int:
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * resource.getpagesize()


def _scenario(case: str, folder: Path):  # type: ignore[no-untyped-def]
    from rled_control.arm.model import ArmModel
    from rled_control.arm.synthetic import serial_arm_urdf
    from rled_control.design.from_arm import scenario_from_arm, start_configuration
    from rled_control.scenario import load_scenario

    if case in ("paper", "ur5", "panda"):
        name = "paper_case1" if case == "paper" else case
        return load_scenario(REPO / "configs" / f"{name}.yaml", check=False)
    joints = int(case.removeprefix("serial").split("-")[0])
    prismatic = (1,) if case.endswith("prismatic") else ()
    axes = "xz" if case.endswith("xz") else "z" if case.endswith("-z") else "xyz"
    path = folder / f"{case}.urdf"
    path.write_text(serial_arm_urdf(joints, seed=joints + 10, prismatic=prismatic))
    arm = ArmModel.from_urdf(path, tip="tip", task_axes=axes)
    q0 = start_configuration(arm)
    rng = np.random.default_rng(joints)
    q_target = np.clip(q0 + rng.uniform(-0.2, 0.2, arm.n), arm.lower_limits, arm.upper_limits)
    return scenario_from_arm(
        arm, arm.position(q_target), q0=q0, kinematic_error=0.2, actuator_error=0.3, seed=0
    )


def measure(case: str, mode: str, samples: int) -> dict[str, object]:
    """Run one case in this process; the peak memory above the start, per sample."""
    from rled_control.commands.run import write_outputs
    from rled_control.errors import SimulationDivergedError
    from rled_control.scenario import simulate
    from rled_control.simulation.run import record_size

    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        scenario = _scenario(case, folder)
        simulation = scenario.simulation.model_copy(
            update={"mode": mode, "output_rate": RATE, "sample_rate": RATE}
        )
        scenario = scenario.model_copy(update={"horizon": samples / RATE, "simulation": simulation})
        resolved = scenario.resolve()
        size = record_size(
            resolved.plant(), resolved.controller(), scenario.horizon, simulation.settings()
        )
        start = _resident_bytes()
        try:
            result = simulate(resolved, progress=False)
        except SimulationDivergedError as error:
            result = error.result
        write_outputs(result, folder / "out", figures=False)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    recorded = int(result.t.size) + 1
    return {
        "case": case,
        "mode": mode,
        "n": int(result.q.shape[1]),
        "r": size.values_per_sample,
        "s": size.state_size,
        "samples": recorded,
        "measured": (peak - start) / recorded,
        "rule": size.peak_bytes_per_sample,
    }


def _child(case: str, mode: str, samples: int) -> dict[str, object] | str:
    child = subprocess.run(
        [sys.executable, __file__, "--samples", str(samples), "--one", case, mode],
        capture_output=True,
        text=True,
        check=False,
    )
    if child.returncode != 0:
        return child.stderr.strip()[-200:]
    row: dict[str, object] = json.loads(child.stdout.strip().splitlines()[-1])
    return row


def main() -> int:
    """Print the table (one child process per case, mode and record length)."""
    from rled_control.results.record_size import FIXED_BYTES

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, nargs="+", default=[50000, 150000])
    parser.add_argument(
        "--cases", nargs="+", choices=list(CASES), default=list(CASES), help="the arms to run"
    )
    parser.add_argument("--one", nargs=2, metavar=("CASE", "MODE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one[0], args.one[1], args.samples[0])))
        return 0
    short, long = args.samples[0], args.samples[-1]
    print(
        f"fixed allowance of the rule: {FIXED_BYTES / 1e6:.0f} MB; lengths {short} and {long} "
        "samples\n"
    )
    print(
        "| arm | used to | mode | n | r | s | growth [B/sample] | rule [B/sample] | "
        "intercept [MB] | rule total / peak (short, long) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in args.cases:
        use = CASES[case]
        for mode in ("continuous", "sampled"):
            rows = [_child(case, mode, samples) for samples in (short, long)]
            failed = [row for row in rows if isinstance(row, str)]
            if failed:
                print(f"| {case} | {use} | {mode} | failed: {failed[0]} |")
                continue
            a, b = (row for row in rows if isinstance(row, dict))
            peaks = [float(row["measured"]) * int(row["samples"]) for row in (a, b)]  # type: ignore[call-overload]
            counts = [int(row["samples"]) for row in (a, b)]  # type: ignore[call-overload]
            growth = (peaks[1] - peaks[0]) / (counts[1] - counts[0])
            intercept = peaks[0] - growth * counts[0]
            rule = int(a["rule"])  # type: ignore[call-overload]
            ratios = [(c * rule + FIXED_BYTES) / p for c, p in zip(counts, peaks, strict=True)]
            print(
                f"| {case} | {use} | {mode} | {a['n']} | {a['r']} | {a['s']} | {growth:.0f} | "
                f"{rule} | {intercept / 1e6:.1f} | {ratios[0]:.2f}, {ratios[1]:.2f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
