"""Scenarios built from an arm by the default rules reach a reachable target to within 1 mm.

The convergence matrix of tracker issue 6: every arm of :mod:`tests.arms` the issue names,
plus a generated 4-DOF chain with a prismatic joint and origin rotations, three seeds of
initial estimates each (kinematic error 20 %, actuator error 30 %). The target is the tip of a
seeded sample configuration 0.3-0.45 m from the start, at least 10 % of every joint range
away from the limits and no closer to a singularity than half the start's σ_min(J) (so it is
reachable by construction).
"""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.design.from_arm import DEFAULT_HORIZON, scenario_from_arm, start_configuration
from rled_control.scenario import Scenario, simulate
from tests.arms import load_arm

pytestmark = pytest.mark.slow

TOLERANCE = 1e-3  # [m]
KINEMATIC_ERROR = 0.2
ACTUATOR_ERROR = 0.3
ARMS = ("paper", "ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "generated4")
SEEDS = (0, 1, 2)


def _box_inertial(mass: float, length: float, width: float) -> str:
    """``<inertial>`` of a box of ``length`` along x, centred half-way along it."""
    side = mass * (2 * width**2) / 12
    end = mass * (length**2 + width**2) / 12
    return (
        f'<inertial><origin xyz="{length / 2} 0 0" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{side}" iyy="{end}" izz="{end}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def generated_urdf() -> str:
    """A 4-DOF chain: revolute, prismatic (tilted origin), two revolutes with rpy offsets."""
    links = {"l1": (3.0, 0.12, 0.1), "l2": (2.0, 0.3, 0.06), "l3": (1.5, 0.25, 0.05)}
    links["l4"] = (0.8, 0.15, 0.04)
    joints = [  # name, type, parent, child, xyz, rpy, axis, limits
        ("j1", "revolute", "base", "l1", "0 0 0.2", "0 0 0", "0 0 1", (-2.8, 2.8)),
        ("j2", "prismatic", "l1", "l2", "0.1 0 0.15", "0 0.3 0", "1 0 0", (0.0, 0.3)),
        ("j3", "revolute", "l2", "l3", "0.2 0.05 0", f"{math.pi / 2} 0 0.2", "0 0 1", (-2.5, 2.5)),
        ("j4", "revolute", "l3", "l4", "0.25 0 0", "0 0 -0.3", "0 0 1", (-2.5, 2.5)),
        ("tip_joint", "fixed", "l4", "tip", "0.15 0 0.02", "0.1 0 0", None, None),
    ]
    body = '<link name="base"/><link name="tip"/>'
    body += "".join(f'<link name="{k}">{_box_inertial(*v)}</link>' for k, v in links.items())
    for name, kind, parent, child, xyz, rpy, axis, limits in joints:
        body += (
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
        )
        if axis is not None and limits is not None:
            body += (
                f'<axis xyz="{axis}"/><limit lower="{limits[0]}" upper="{limits[1]}" '
                'effort="100" velocity="2"/>'
            )
        body += "</joint>"
    return f'<robot name="generated4">{body}</robot>'


@pytest.fixture(scope="module")
def generated_arm(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    """The generated 4-DOF chain, written to a temporary URDF file."""
    path = Path(tmp_path_factory.mktemp("generated")) / "generated4.urdf"
    path.write_text(generated_urdf())
    return ArmModel.from_urdf(path, tip="tip")


def reachable_target(arm: ArmModel, q0: np.ndarray, seed: int = 3) -> np.ndarray:
    """The tip of the first seeded sample configuration that suits a regulation test."""
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    margin = 0.1 * (upper - lower)
    rng = np.random.default_rng(seed)
    start = arm.position(q0)
    sigma_start = np.linalg.svd(arm.jacobian(q0), compute_uv=False)[-1]
    for _ in range(5000):
        q = rng.uniform(lower + margin, upper - margin)
        distance = np.linalg.norm(arm.position(q) - start)
        sigma = np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1]
        if 0.3 <= distance <= 0.45 and sigma >= 0.5 * sigma_start:
            return arm.position(q)
    raise RuntimeError(f"no target 0.3-0.45 m from the start of {arm}")


@cache
def _case(name: str, urdf_dir: str) -> tuple[ArmModel, np.ndarray]:
    if name == "generated4":
        arm = ArmModel.from_urdf(Path(urdf_dir) / "generated4.urdf", tip="tip")
    else:
        arm = load_arm(name)
    return arm, reachable_target(arm, start_configuration(arm))


def _scenario(name: str, seed: int, generated: ArmModel) -> Scenario:
    arm, target = _case(name, str(Path(generated.urdf_path).parent))
    return scenario_from_arm(
        arm,
        target.tolist(),
        kinematic_error=KINEMATIC_ERROR,
        actuator_error=ACTUATOR_ERROR,
        seed=seed,
        name=f"{name}_seed{seed}",
    )


def _cli_arguments(name: str, seed: int, generated: ArmModel, out: Path) -> list[str]:
    """``rled-control run`` arguments that regulate arm ``name`` to its test target."""
    arm, target = _case(name, str(Path(generated.urdf_path).parent))
    if name == "generated4":
        source = ["--urdf", str(generated.urdf_path)]
    elif name == "paper":
        source = ["--urdf", str(arm.urdf_path), "--task-axes", "xy", "--gravity", "0", "-9.81", "0"]
    else:
        source = ["--robot", name]
    return [
        "run",
        *source,
        "--tip",
        arm.tip,
        "--target",
        *(repr(float(x)) for x in target),
        "--kinematic-error",
        str(KINEMATIC_ERROR),
        "--actuator-error",
        str(ACTUATOR_ERROR),
        "--seed",
        str(seed),
        "--out",
        str(out),
        "--no-progress",
        "--no-figures",
    ]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ARMS)
def test_default_rules_reach_the_target_within_a_millimetre(
    name: str, seed: int, generated_arm: ArmModel, tmp_path: Path
) -> None:
    """From the command line, default motors, damping and gains regulate the tip to 1 mm.

    ``rled-control run --robot/--urdf ... --target ... --kinematic-error 0.2
    --actuator-error 0.3 --seed N``: the tip ends within 1 mm, stays there from some time
    before the horizon on, θ̂_J never leaves its bounds and θ̂_K stays positive; the start
    is at least 0.3 m from the target.
    """
    from rled_control.cli import main
    from rled_control.results.result import SimulationResult

    assert main(_cli_arguments(name, seed, generated_arm, tmp_path)) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    result = SimulationResult.load(tmp_path / "result.npz")
    arm, target = _case(name, str(Path(generated_arm.urdf_path).parent))
    assert np.linalg.norm(result.X[0] - target) >= 0.3
    assert not summary["truncated"]
    assert summary["simulated_time"] == pytest.approx(summary["horizon"])  # the rule's horizon
    assert summary["final_error_norm"] <= TOLERANCE
    settling = summary["settling_time"]
    assert settling is not None and settling < DEFAULT_HORIZON  # within 1 mm from then on
    assert summary["theta_J_in_bounds"] is True
    assert summary["theta_K_positive"]


def test_cli_run_matches_the_python_api(generated_arm: ArmModel, tmp_path: Path) -> None:
    """The command line builds the same scenario as scenario_from_arm (same trajectory)."""
    from rled_control.cli import main
    from rled_control.results.result import SimulationResult

    assert main(_cli_arguments("paper", 1, generated_arm, tmp_path)) == 0
    from_cli = SimulationResult.load(tmp_path / "result.npz")
    direct = simulate(_scenario("paper", 1, generated_arm), progress=False)
    np.testing.assert_allclose(from_cli.q, direct.q, rtol=0, atol=1e-12)
