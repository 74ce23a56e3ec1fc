"""Benchmark of the kinematic regressor: build, cached load and evaluation cost.

Run ``.venv/bin/python benchmarks/bench_regressor.py`` (``--quick`` for fewer repeats).

1. Panda (7 DOF, tip ``panda_hand_tcp``): cold build and cached load, each in a fresh Python
   process (imports included, as a user would see them), and the median time of one
   ``position``, ``jacobian``, ``Y``, ``Y0`` and ``jacobian_dot`` call for both backends, next
   to Pinocchio's own frame Jacobian (``computeFrameJacobian``, the floor).
2. Scaling on generated chains of 2 to 20 revolute joints with arbitrary axes and origin
   rotations (dense, the worst case): build time, program size and evaluation time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
import timeit
from collections.abc import Callable

import numpy as np

PYTHON = sys.executable

_CHILD = textwrap.dedent(
    """
    import json, sys, time
    start = time.perf_counter()
    from rled_control.kinematics import KinematicRegressor
    regressor = KinematicRegressor.from_urdf(
        sys.argv[1], sys.argv[2], cache_dir=sys.argv[3], backend=sys.argv[4]
    )
    seconds = time.perf_counter() - start
    info = regressor.build_info
    print(json.dumps({
        "seconds": seconds, "inside": info.seconds, "from_cache": info.from_cache,
        "symbolic": info.symbolic_seconds, "codegen": info.codegen_seconds,
        "compile": info.compile_seconds, "backend": info.backend,
    }))
    """
)


def median_microseconds(function: Callable[[], object], repeats: int) -> float:
    """Median over ``repeats`` batches (of about 50 ms each) of one call's time [µs]."""
    timer = timeit.Timer(function)
    single = max(timer.timeit(20) / 20, 1e-9)
    number = max(1, int(0.05 / single))
    return statistics.median(timer.timeit(number) / number for _ in range(repeats)) * 1e6


def child_build(urdf: str, tip: str, cache: str, backend: str) -> dict[str, float]:
    """Construct a regressor in a fresh interpreter; its timings."""
    output = subprocess.run(
        [PYTHON, "-c", _CHILD, urdf, tip, cache, backend],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    result: dict[str, float] = json.loads(output.strip().splitlines()[-1])
    return result


def generated_chain(joints: int, seed: int = 0) -> str:
    """URDF text of a chain of revolute joints with random axes, origins and rotations."""
    rng = np.random.default_rng(seed)
    parts = ['<robot name="bench"><link name="base"/>']
    parent = "base"
    for index in range(joints + 1):
        child = f"l{index}"
        xyz = " ".join(repr(float(v)) for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(repr(float(v)) for v in rng.uniform(-np.pi, np.pi, 3))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joint_type = "fixed" if index == joints else "continuous"
        axis_text = " ".join(repr(float(a)) for a in axis)
        axis_element = "" if joint_type == "fixed" else f'<axis xyz="{axis_text}"/>'
        parts.append(
            f'<link name="{child}"/><joint name="j{index}" type="{joint_type}">'
            f'<parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_element}</joint>'
        )
        parent = child
    parts.append("</robot>")
    return "".join(parts)


def evaluation_times(regressor: object, repeats: int) -> dict[str, float]:
    """Median call times [µs] of the numeric API at a random state."""
    from rled_control.kinematics import KinematicRegressor

    assert isinstance(regressor, KinematicRegressor)  # noqa: S101 (benchmark script)
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, regressor.n)
    qd = rng.normal(size=regressor.n)
    theta = regressor.theta_nominal.copy()
    theta_dot = rng.normal(size=regressor.l)
    return {
        "position": median_microseconds(lambda: regressor.position(q, theta), repeats),
        "jacobian": median_microseconds(lambda: regressor.jacobian(q, theta), repeats),
        "Y": median_microseconds(lambda: regressor.Y(q, qd), repeats),
        "Y0": median_microseconds(lambda: regressor.Y0(q, qd), repeats),
        "jacobian_dot": median_microseconds(
            lambda: regressor.jacobian_dot(q, qd, theta, theta_dot), repeats
        ),
    }


def bench_panda(repeats: int, builds: int) -> None:
    """Section 1: the Panda arm."""
    import pinocchio as pin

    from rled_control.arm.model import ArmModel, example_robot_data_urdf
    from rled_control.kinematics import KinematicRegressor

    urdf, _ = example_robot_data_urdf("panda")
    tip = "panda_hand_tcp"
    print("## Panda (7 DOF, tip panda_hand_tcp)\n")
    print("| step | backend | median [s] | runs | detail |")
    print("|---|---|---|---|---|")
    for backend in ("c", "python"):
        cold, cached, inside = [], [], []
        details = []
        for _ in range(builds):
            with tempfile.TemporaryDirectory() as cache:
                first = child_build(str(urdf), tip, cache, backend)
                second = child_build(str(urdf), tip, cache, backend)
            if first["from_cache"] or not second["from_cache"]:
                raise RuntimeError("cache did not behave as expected")
            cold.append(first["seconds"])
            inside.append(second["inside"])
            cached.append(second["seconds"])
            details.append(first)
        detail = details[len(details) // 2]
        print(
            f"| cold build (fresh process, imports included) | {backend} | "
            f"{statistics.median(cold):.3f} | {builds} | symbolic {detail['symbolic']:.3f} s, "
            f"identify+codegen {detail['codegen']:.3f} s, C compile {detail['compile']:.3f} s |"
        )
        print(
            f"| cached load (constructor only) | {backend} | {statistics.median(inside):.4f} | "
            f"{builds} | fresh process incl. imports: {statistics.median(cached):.3f} s |"
        )
    print()

    arm = ArmModel.from_example_robot_data("panda", tip)
    with tempfile.TemporaryDirectory() as cache:
        compiled = KinematicRegressor(arm, cache_dir=cache, backend="c")
        python = KinematicRegressor(arm, cache_dir=cache, backend="python")
        rows = {
            "c": evaluation_times(compiled, repeats),
            "python": evaluation_times(python, repeats),
        }
    model, data = arm.pinocchio_model, arm.pinocchio_model.createData()
    q = np.random.default_rng(1).uniform(-1, 1, model.nq)
    floor = median_microseconds(
        lambda: pin.computeFrameJacobian(
            model, data, q, arm.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ),
        repeats,
    )
    arm_jacobian = median_microseconds(lambda: arm.jacobian(q), repeats)
    print(f"Evaluation, median of {repeats} batches [µs per call]:\n")
    print("| backend | position | jacobian | Y | Y0 | jacobian_dot |")
    print("|---|---|---|---|---|---|")
    for backend, times in rows.items():
        print(f"| {backend} | " + " | ".join(f"{v:.2f}" for v in times.values()) + " |")
    print(
        f"\nPinocchio computeFrameJacobian (FK included): {floor:.2f} µs; "
        f"ArmModel.jacobian (with numpy copies): {arm_jacobian:.2f} µs\n"
    )


def bench_scaling(repeats: int, sizes: list[int]) -> None:
    """Section 2: generated chains of growing length."""
    from rled_control.kinematics import KinematicRegressor

    print("## Scaling on generated chains (continuous joints, arbitrary axes and rotations)\n")
    print(
        "| joints | l | assignments | symbolic [s] | identify+codegen [s] | C compile [s] | "
        "J c [µs] | Y c [µs] | J py [µs] | Y py [µs] | Jdot c [µs] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for joints in sizes:
        text = generated_chain(joints)
        with tempfile.TemporaryDirectory() as cache:
            compiled = KinematicRegressor.from_urdf_text(text, f"l{joints}", cache_dir=cache)
            python = KinematicRegressor.from_urdf_text(
                text, f"l{joints}", cache_dir=cache, backend="python"
            )
            info = compiled.build_info
            c_times = evaluation_times(compiled, repeats)
            py_times = evaluation_times(python, repeats)
        print(
            f"| {joints} | {compiled.l} | {info.assignments} | {info.symbolic_seconds:.3f} | "
            f"{info.codegen_seconds:.3f} | {info.compile_seconds:.3f} | "
            f"{c_times['jacobian']:.2f} | {c_times['Y']:.2f} | {py_times['jacobian']:.2f} | "
            f"{py_times['Y']:.2f} | {c_times['jacobian_dot']:.2f} |"
        )
    print()


def main() -> None:
    """Run the benchmark and print Markdown tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and sizes")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    builds = 1 if args.quick else 3
    sizes = [2, 8, 20] if args.quick else [2, 4, 8, 12, 16, 20]
    bench_panda(repeats, builds)
    bench_scaling(repeats, sizes)


if __name__ == "__main__":
    main()
