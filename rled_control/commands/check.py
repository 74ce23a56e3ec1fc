"""``rled-control check``: the paper's stability conditions and the exact local test for a scenario.

``rled-control check CONFIG`` (or the any-arm options of ``run``, and ``--controller NAME``)
prints :meth:`rled_control.analysis.stability.StabilityReport.format`: the sufficient conditions
(20), (33), (34) for the scenario's gains, each with its margin, as sampled estimates over the
stated sample (``--samples``, ``--seed``, ``--speed-bound``; the speed bound defaults to the URDF's
velocity limits), then the eigenvalues of the closed loop linearised at its rest at the target with
the verdict line ``stable`` or ``unstable``.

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
    )
    print(report.format())
    return 0 if report.local.stable else UNSTABLE
