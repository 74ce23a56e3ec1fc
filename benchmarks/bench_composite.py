"""The composite kinematic term: Γ on the paper's case, the default rule on many arms, excitation.

Usage::

    .venv/bin/python benchmarks/bench_composite.py [--part paper rule excitation]
        [--seeds 0 1 2] [--arms NAME ...] [--camera RATE LATENCY_MS] [--hold]

Three tables (DESIGN.md section 5, :func:`rled_control.design.defaults.composite_gain`):

``paper``
    ``configs/paper_case1.yaml`` and ``paper_case2.yaml`` (continuous, 10 s) for Γ = 0, 1, 3,
    the rule's Γ and 50:
    settling time (1 mm), final ‖e‖, ‖ε‖ = ‖h(q, θ̂_J) − X‖ at 1 s, 3 s and the end, peak current.
``rule``
    Every arm regulated by the default rules of :mod:`rled_control.design.from_arm` (±20 %
    kinematic, ±30 % actuator errors, seeds ``--seeds``, a target 0.3-0.45 m away, the builder's own
    horizon), built with ``composite=False`` (Γ = 0) and with the default (the rule's Γ):
    settling time, final ‖e‖, final ‖ε‖ and wall time. The arms are split into the ones looked
    at while the rule's constant was chosen and held-out ones (UR5, the builder tests' 4-DOF
    chain, two generated chains). ``--arms`` picks some. ``--camera 30 100`` runs them sampled
    at 1 kHz with a 30 Hz camera 100 ms late (forward prediction; ``--hold`` for the hold).
``excitation``
    The paper's robot through a sequence of set-points (each run continuing the last, as
    :func:`rled_control.simulation.setpoints.run_setpoints` does) with Γ = 0, the rule's Γ, and the
    rule's Γ plus an experimental memory of past rest frames (:class:`RestMemory`, not part of
    the package): ‖θ̂_J − θ_J‖ and ‖ε‖ at the end of each set-point.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rled_control.arm.model import ArmModel  # noqa: E402
from rled_control.arm.synthetic import serial_arm_urdf  # noqa: E402
from rled_control.controllers.spid.law import SPIDController  # noqa: E402
from rled_control.design.defaults import composite_gain  # noqa: E402
from rled_control.design.from_arm import scenario_from_arm, start_configuration  # noqa: E402
from rled_control.errors import SimulationDivergedError  # noqa: E402
from rled_control.plant.camera import Camera  # noqa: E402
from rled_control.scenario import ResolvedScenario, load_scenario  # noqa: E402
from rled_control.simulation.run import run_closed_loop  # noqa: E402
from tests.arms import load_arm  # noqa: E402
from tests.test_builder import generated_urdf, reachable_target  # noqa: E402
from tests.wrapped import WrappedController  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TUNING_ARMS = ("paper", "ur3", "ur10", "panda", "xarm7", "z1", "kinova")
HELD_OUT_ARMS = ("ur5", "generated4", "serial5_rpy", "serial6_prismatic")
#: arms nobody looked at for the rule, added when it was re-checked under the later rules
#: (damping-limited α from the believed goal)
LATER_ARMS = ("so101", "finger_edu", "baxter", "double_pendulum", "asr_twodof")


def controller(resolved: ResolvedScenario, gamma: float) -> SPIDController:
    """The scenario's SP-ID controller with Γ = ``gamma``."""
    gains = dataclasses.replace(resolved.controller_settings.gains, Gamma=gamma)
    return resolved.controller().with_gains(gains)


def believed_error(control: SPIDController, result: Any) -> np.ndarray:
    """‖h(q, θ̂_J) − X‖ along a run [m]."""
    return np.linalg.norm(control.prediction_error_many(result.X, result.q, result.theta_J), axis=1)


def at(result: Any, values: np.ndarray, t: float) -> float:
    """``values`` at the first output time ≥ t."""
    return float(values[min(int(np.searchsorted(result.t, t)), values.size - 1)])


def millimetres(value: float | None) -> str:
    """A length [m] in mm, 3 significant digits."""
    return "—" if value is None or not math.isfinite(value) else f"{value * 1e3:.3g}"


def seconds(value: float | None) -> str:
    """A time [s], or — for never."""
    return "—" if value is None else f"{value:.2f}"


def paper_table(case: int) -> None:
    """Γ on one of the paper's cases."""
    resolved = load_scenario(REPO / "configs" / f"paper_case{case}.yaml").resolve()
    gains = resolved.controller_settings.gains
    rule = composite_gain(resolved.arm, resolved.regressor, gains, start=resolved.q0)
    settings = dataclasses.replace(resolved.simulation, output_rate=100.0)
    print(
        f"## paper case {case} (continuous, 10 s); rule: r = {rule.integral_rate:.3g} 1/s, "
        f"σ̄_h² = {rule.position_sigma_squared:.3g}, Γ = {rule.Gamma:.3g}\n"
    )
    print(
        "| Γ | settling [s] | final ‖e‖ [mm] | ‖ε‖ 1 s [mm] | ‖ε‖ 3 s [mm] | final ‖ε‖ [mm] "
        "| peak max abs(I) [A] | final ‖θ̂_J − θ_J‖ [mm] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for gamma in (0.0, 1.0, 3.0, rule.Gamma, 50.0):
        control = controller(resolved, gamma)
        result = run_closed_loop(resolved.plant(), control, resolved.q0, 10.0, settings)
        epsilon = believed_error(control, result)
        theta_error = float(np.linalg.norm(result.theta_J[-1] - resolved.theta_J_true))
        print(
            f"| {gamma:.3g} | {seconds(result.settling_time())} | "
            f"{millimetres(result.error_norm[-1])} | {millimetres(at(result, epsilon, 1.0))} | "
            f"{millimetres(at(result, epsilon, 3.0))} | {millimetres(epsilon[-1])} | "
            f"{np.max(np.abs(result.I)):.3g} | {millimetres(theta_error)} |",
            flush=True,
        )
    print()


def load(name: str, folder: Path) -> ArmModel:
    """A tuning or held-out arm."""
    generated = {
        "generated4": generated_urdf,
        "serial5_rpy": lambda: serial_arm_urdf(5, seed=3, rpy_offsets=True),
        "serial6_prismatic": lambda: serial_arm_urdf(6, seed=4, prismatic=(2,)),
    }
    if name in generated:
        path = folder / f"{name}.urdf"
        path.write_text(generated[name]())
        return ArmModel.from_urdf(path, tip="tip")
    return load_arm(name)


def rule_table(seeds: list[int], camera: Camera | None, arms: list[str]) -> None:
    """The default rules with the composite term (the rule's Γ) against Γ = 0."""
    mode = "continuous" if camera is None else "sampled"
    print(
        f"\n## default rule (c_Γ = 10) on any arm, {mode}"
        + (
            ""
            if camera is None
            else f", camera {camera.rate:g} Hz, {camera.latency * 1e3:g} ms, "
            f"{'predict' if camera.predict else 'hold'}"
        )
        + "\n"
    )
    print(
        "| arm | seed | l | horizon [s] | σ̄_h² | Γ | settling Γ=0 / rule [s] | "
        "final ‖e‖ Γ=0 / rule [mm] | final ‖ε‖ Γ=0 / rule [mm] | wall Γ=0 / rule [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        groups = (("tuning", TUNING_ARMS), ("held out", HELD_OUT_ARMS), ("later", LATER_ARMS))
        for group, names in groups:
            for name in (name for name in names if not arms or name in arms):
                arm = load(name, Path(folder))
                q0 = start_configuration(arm)
                try:
                    target = reachable_target(arm, q0)
                except RuntimeError as error:  # a small arm: no target 0.3-0.45 m away
                    print(f"| {name} ({group}) | — | {error} |", flush=True)
                    continue
                for seed in seeds:
                    cells = []
                    for composite in (False, True):
                        scenario = scenario_from_arm(
                            arm,
                            target.tolist(),
                            kinematic_error=0.2,
                            actuator_error=0.3,
                            seed=seed,
                            mode=mode,
                            composite=composite,
                        )
                        resolved = scenario.resolve()
                        control = resolved.controller()
                        settings = dataclasses.replace(
                            resolved.simulation, output_rate=100.0, camera=camera
                        )
                        started = time.perf_counter()
                        try:
                            result = run_closed_loop(
                                resolved.plant(),
                                control,
                                resolved.q0,
                                scenario.horizon,
                                settings,
                                progress=False,
                            )
                        except SimulationDivergedError as error:
                            result = error.result
                        wall = time.perf_counter() - started
                        cells.append((result, believed_error(control, result), wall))
                    gains = resolved.controller_settings.gains
                    rule = composite_gain(arm, resolved.regressor, gains, start=resolved.q0)
                    (plain, e0, w0), (composite_run, e1, w1) = cells
                    settling = f"{seconds(plain.settling_time())} / "
                    settling += seconds(composite_run.settling_time())
                    final = f"{millimetres(plain.error_norm[-1])} / "
                    final += millimetres(composite_run.error_norm[-1])
                    print(
                        f"| {name} ({group}) | {seed} | {resolved.regressor.l} | "
                        f"{scenario.horizon:.3g} | {rule.position_sigma_squared:.3g} | "
                        f"{float(np.max(gains.Gamma)):.3g} | {settling} | {final} | "
                        f"{millimetres(e0[-1])} / {millimetres(e1[-1])} | {w0:.1f} / {w1:.1f} |",
                        flush=True,
                    )


class RestMemory(WrappedController):
    """EXPERIMENT, not part of the package: the SP-ID law plus a memory of past rest frames.

    Adds −L₁ Σ_k Y_hᵀ(q_k) Γ (h(q_k, θ̂_J) − X_k) to θ̂̇_J, over the (q_k, X_k) measured at the
    end of each earlier set-point ("concurrent learning"): ε_k = −Y_h(q_k) Δθ_J exactly, so
    the section 5 argument carries over term by term; unlike the instantaneous composite term
    it keeps pulling θ̂_J towards the intersection of the earlier rest constraints. The extra
    rate is not projected nor seen by İ_d (interior runs; a sketch to measure, not a law).
    """

    def __init__(self, inner: SPIDController, stored: list[tuple[np.ndarray, np.ndarray]]):
        super().__init__(inner)
        self.stored = stored
        n, l = inner.n, inner.l  # noqa: E741
        self.theta_J = slice(2 * n, 2 * n + l)  # the θ̂_J block of the state (SPIDState)

    def retargeted(self, target: Any) -> RestMemory:  # noqa: D102
        return RestMemory(self.inner.retargeted(target), self.stored)

    def step(self, measurement: Any, state: np.ndarray) -> Any:  # noqa: D102
        out = self.inner.step(measurement, state)
        if self.stored:
            regressor, theta = self.inner.regressor, state[self.theta_J]
            gamma = self.inner.gains.Gamma
            pull = sum(
                regressor.Y_h(q).T @ (gamma * (regressor.position(q, theta) - X))
                for q, X in self.stored
            )
            out.state_derivative[self.theta_J] -= self.inner.gains.L_1 * pull
        return out


def excitation_table() -> None:
    """θ̂_J through a set-point sequence on the paper's robot (sampled, 1 kHz)."""
    resolved = load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()
    gains = resolved.controller_settings.gains
    rule = composite_gain(resolved.arm, resolved.regressor, gains, start=resolved.q0)
    sampled = dataclasses.replace(resolved.simulation, mode="sampled", output_rate=100.0)
    targets = [(0.5, 0.55), (0.35, 0.49), (0.7, 0.57), (0.6, 0.2), (0.5, 0.55)]
    print(
        f"\n## excitation: paper robot, set-points of 8 s (sampled 1 kHz), Γ = 0, Γ = "
        f"{rule.Gamma:.3g} (the law), and Γ = {rule.Gamma:.3g} with a memory of past rest "
        "frames (an experiment, RestMemory)\n"
    )
    print(
        "| set-point X_d [m] | q₂ at rest [rad] | ‖θ̂_J − θ_J‖ Γ=0 / law / memory [mm] | "
        "‖ε‖ Γ=0 / law / memory [mm] | ‖e‖ law [mm] |"
    )
    print("|---|---|---|---|---|")
    true = resolved.theta_J_true
    columns = []
    for gamma, memory in ((0.0, False), (rule.Gamma, False), (rule.Gamma, True)):
        control = controller(resolved, gamma)
        stored: list[tuple[np.ndarray, np.ndarray]] = []
        runner: Any = RestMemory(control, stored) if memory else control
        rows = []
        q, qd, current, state = resolved.q0, None, None, None
        for target in targets:
            segment = run_closed_loop(
                resolved.plant(),
                runner.retargeted(np.array(target)),
                q,
                8.0,
                sampled,
                qd0=qd,
                I0=current,
                controller_state0=state,
                progress=False,
            )
            q, qd, current = segment.q[-1], segment.qd[-1], segment.I[-1]
            state = segment.final_controller_state
            stored.append((q.copy(), segment.X[-1].copy()))
            rows.append((segment, float(np.linalg.norm(segment.theta_J[-1] - true))))
            rows[-1] += (float(believed_error(control, segment)[-1]),)
        columns.append(rows)
    for index, target in enumerate(targets):
        segment = columns[1][index][0]
        distance = " / ".join(millimetres(column[index][1]) for column in columns)
        believed = " / ".join(millimetres(column[index][2]) for column in columns)
        print(
            f"| {target} | {segment.q[-1][1]:.2f} | {distance} | {believed} | "
            f"{millimetres(segment.error_norm[-1])} |"
        )
    print(
        f"\nθ_J = {true.round(4).tolist()}, θ̂_J(0) = "
        f"{resolved.controller_settings.estimates.theta_J.round(4).tolist()}"
    )


def main() -> int:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", nargs="+", default=["paper", "rule", "excitation"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--camera", type=float, nargs=2, metavar=("RATE", "LATENCY_MS"))
    parser.add_argument("--hold", action="store_true")
    parser.add_argument("--arms", nargs="+", default=[], help="only these arms (rule table)")
    args = parser.parse_args()
    started = time.perf_counter()
    print(f"# composite kinematic adaptation ({time.strftime('%Y-%m-%d')})\n")
    if "paper" in args.part:
        for case in (1, 2):
            paper_table(case)
    if "rule" in args.part:
        camera = None
        if args.camera is not None:
            camera = Camera(args.camera[0], args.camera[1] * 1e-3, predict=not args.hold)
        rule_table(args.seeds, camera, args.arms)
    if "excitation" in args.part:
        excitation_table()
    print(f"\n(wall time {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
