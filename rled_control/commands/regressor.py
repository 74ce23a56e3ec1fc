"""``rled-control regressor --urdf PATH | --robot NAME --tip FRAME``: the kinematic regressor.

Derives it (or loads it from the cache) and describes it. The URDF may also be given as a
positional argument (``rled-control regressor URDF --tip FRAME``).

Prints the parameter table (name, nominal value, unit), the parameters dropped as
unidentifiable and those identifiable only as a sum, and the build and evaluation timings.
"""

from __future__ import annotations

import argparse
import timeit
from collections.abc import Callable

import numpy as np

from rled_control.commands.arm_options import add_arm_arguments, arm_from_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the command's arguments to ``parser``."""
    add_arm_arguments(parser, positional=True, dynamics=False)
    parser.add_argument(
        "--param",
        action="append",
        metavar="NAME",
        dest="parameters",
        help="a parameter <joint>.x|y|z to estimate (repeatable; default: every nonzero "
        "translation of the chain)",
    )
    parser.add_argument(
        "--backend", choices=("auto", "c", "python"), default="auto", help="numeric backend"
    )
    parser.add_argument("--cache-dir", metavar="DIR", help="regressor cache folder")
    parser.add_argument("--no-cache", action="store_true", help="always rebuild, write nothing")


def _median_microseconds(function: Callable[[], object], repeats: int = 5) -> float:
    """Median over ``repeats`` batches of about 20 ms of one call's time [µs]."""
    timer = timeit.Timer(function)
    single = max(timer.timeit(10) / 10, 1e-9)
    number = max(1, int(0.02 / single))
    return float(np.median([timer.timeit(number) / number for _ in range(repeats)])) * 1e6


def run(args: argparse.Namespace) -> int:
    """Build the regressor and print its description; return the exit code."""
    from rled_control.kinematics import KinematicRegressor

    cache_dir: str | bool | None = False if args.no_cache else args.cache_dir
    arm = arm_from_arguments(args)
    regressor = KinematicRegressor(
        arm, parameters=args.parameters, cache_dir=cache_dir, backend=args.backend
    )
    chain = regressor.chain
    print(
        f"kinematic regressor of {arm.urdf_path}: base '{chain.base}' -> tip '{regressor.tip}', "
        f"task axes '{regressor.task_axes}'"
    )
    print(f"joint vector (n = {regressor.n}): {', '.join(regressor.joint_names)}")
    print(f"parameters theta_J (l = {regressor.l}, rank of Y_J = {regressor.rank}):")
    width = max([len("name"), *(len(name) for name in regressor.names)])
    print(f"  {'name':<{width}}  {'nominal':>12}  unit")
    for name, value in zip(regressor.names, regressor.theta_nominal, strict=True):
        print(f"  {name:<{width}}  {value:>12.6g}  m")
    if regressor.dropped:
        print("dropped (identically zero column, not identifiable from the task velocity):")
        for name in regressor.dropped:
            print(f"  {name} = {chain.translation_value(name):.6g} m (kept as a known constant)")
    else:
        print("dropped: none")
    if regressor.merged:
        print("merged (identical columns, identifiable only as their sum):")
        for group in regressor.merged:
            print(f"  {' + '.join(group)}")
    else:
        print("merged: none")

    info = regressor.build_info
    if info.from_cache:
        print(f"build: loaded from cache in {info.seconds * 1e3:.1f} ms ({info.cache_file})")
    else:
        print(
            f"build: {info.seconds:.3f} s (symbolic {info.symbolic_seconds:.3f} s, "
            f"identifiability and code {info.codegen_seconds:.3f} s, "
            f"C compile {info.compile_seconds:.3f} s), {info.assignments} assignments"
        )
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, regressor.n)
    qd = rng.standard_normal(regressor.n)
    theta = regressor.theta_nominal.copy()
    theta_dot = rng.standard_normal(regressor.l)
    timings = {
        "position": _median_microseconds(lambda: regressor.position(q, theta)),
        "jacobian": _median_microseconds(lambda: regressor.jacobian(q, theta)),
        "Y": _median_microseconds(lambda: regressor.Y(q, qd)),
        "Y0": _median_microseconds(lambda: regressor.Y0(q, qd)),
        "jacobian_dot": _median_microseconds(
            lambda: regressor.jacobian_dot(q, qd, theta, theta_dot)
        ),
    }
    listing = ", ".join(f"{name} {value:.2f} us" for name, value in timings.items())
    print(f"evaluation ({regressor.backend} backend, median): {listing}")
    return 0
