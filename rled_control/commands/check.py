"""``rled-control check``: the paper's stability conditions and the exact local test for a scenario.

``rled-control check CONFIG`` (or the any-arm options of ``run``, and ``--controller NAME``)
prints :meth:`rled_control.analysis.stability.StabilityReport.format`: the sufficient conditions
(20), (33), (34) for the scenario's gains, each with its margin, as sampled estimates over the
stated sample (``--samples``, ``--seed``, ``--speed-bound``; the speed bound defaults to the URDF's
velocity limits), then the eigenvalues of the closed loop linearised at its rest at the target, with
the estimates frozen where ``--frozen-at`` says (initial, final: at the end of a run of the
scenario, or both) and the report names it, and the verdict line ``stable`` or ``unstable``.

``--along-run`` (SP-ID only) also simulates the scenario (the Python path's right-hand side,
every state kept, ``--along-run-rate`` Hz) and checks the Lyapunov identities along it
(:func:`rled_control.analysis.along_run.along_run`): dV₂/dt against −W₂ and the named terms the
paper's (23) and (42) leave out, printing ``Lyapunov residual along the run: <number>`` and
the intervals where W < 0.

Exit status: 0 when the local test says stable, 1 when it says unstable, 2 on bad input. The
sufficient conditions do not set the status: they are conservative, and failing them proves
nothing.
"""

from __future__ import annotations

import argparse

from rled_control.commands.argument_types import positive_number
from rled_control.commands.scenario_options import (
    add_scenario_arguments,
    scenario_from_arguments,
)

#: Exit status of an unstable local test.
UNSTABLE = 1


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    add_scenario_arguments(parser, controller=True)
    parser.add_argument(
        "--speed-bound",
        type=positive_number,
        nargs="+",
        default=None,
        metavar="W",
        help="joint-speed bound of (25), one value or one per joint [rad/s] (default: the "
        "URDF's velocity limits)",
    )
    parser.add_argument(
        "--samples", type=_positive_int, default=None, help="sampled configurations (512)"
    )
    parser.add_argument("--sample-seed", type=int, default=0, help="seed of the samples")
    parser.add_argument(
        "--frozen-at",
        choices=("initial", "final", "both"),
        default="initial",
        help="where the local test freezes the estimates: their initial values (default), "
        "those a run of the scenario ends with, or both (unstable if either is)",
    )
    parser.add_argument(
        "--along-run",
        action="store_true",
        help="also simulate and check dV/dt = −W + the named terms along the run (SP-ID)",
    )
    parser.add_argument(
        "--along-run-rate",
        type=positive_number,
        default=100.0,
        metavar="HZ",
        help="states per second checked by --along-run (default 100)",
    )
    parser.add_argument(
        "--centred-at-rest",
        action="store_true",
        help="with --along-run and torque_adaptation: complete, also check V centred at the "
        "rest (z − z*, z* = −K_I⁻¹ g(q*); issue 22 item 2)",
    )
    parser.add_argument(
        "--along-run-horizon",
        type=positive_number,
        default=None,
        metavar="S",
        help="simulated duration of --along-run [s] (default: the scenario's horizon)",
    )


def run(args: argparse.Namespace) -> int:
    """Build the scenario, evaluate both tests, print the report.

    Returns:
        0 (locally stable) or :data:`UNSTABLE`.
    """
    from rled_control.analysis.conditions import SAMPLE_COUNT
    from rled_control.analysis.stability import check_stability

    scenario, _ = scenario_from_arguments(args)
    report = check_stability(
        scenario,
        speed_bound=None if args.speed_bound is None else args.speed_bound,
        samples=SAMPLE_COUNT if args.samples is None else args.samples,
        seed=args.sample_seed,
        frozen_at=args.frozen_at,
    )
    print(report.format())
    if args.along_run:
        print("")
        print(
            _along_run(scenario, args.along_run_rate, args.along_run_horizon, args.centred_at_rest)
        )
    return 0 if report.stable else UNSTABLE


def _along_run(scenario: object, rate: float, horizon: float | None, centred: bool = False) -> str:
    """Simulate the scenario and format :func:`rled_control.analysis.along_run.along_run`.

    Raises:
        InvalidParameterError: the scenario's controller is not SP-ID.
    """
    from rled_control.analysis.along_run import along_run, closed_loop_states
    from rled_control.controllers.spid import SPIDController
    from rled_control.errors import InvalidParameterError
    from rled_control.scenario import ResolvedScenario

    resolved = scenario if isinstance(scenario, ResolvedScenario) else scenario.resolve()  # type: ignore[attr-defined]
    controller = resolved.controller()
    if not isinstance(controller, SPIDController):
        raise InvalidParameterError(
            "--along-run",
            resolved.controller_type.name,
            "checks SP-ID's V₁, V₂ of (18), (43); use it with controller type spid",
        )
    plant = resolved.plant()
    settings = resolved.simulation
    times, states = closed_loop_states(
        plant,
        controller,
        resolved.q0,
        float(resolved.scenario.horizon if horizon is None else horizon),
        rate=rate,
        method=settings.method,
    )
    text = along_run(plant, controller, resolved.theta_J_true, times, states).format()
    if centred:
        shifted = along_run(
            plant, controller, resolved.theta_J_true, times, states, centred_at_rest=True
        )
        text += "\n\n" + shifted.format()
    return text
