"""Planning: every combination once, stable run ids, reachable targets, and each run's scenario.

A run's scenario is checked against the algorithm it stands for: an arm run against
``scenario_from_arm`` with the same arguments (what ``rled-control run --robot`` does), a
config run's redrawn estimates against ``draw_estimates`` around the URDF's θ_J.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from rled_control.arm.ik import inverse_kinematics
from rled_control.arm.model import ArmModel
from rled_control.design.from_arm import scenario_from_arm
from rled_control.design.uncertainty import draw_estimates
from rled_control.scenario import load_scenario
from rled_control.sweep import SweepSpec, plan_sweep
from rled_control.sweep.recipe import scenario_for_run
from rled_control.sweep.targets import LIMIT_MARGIN, TARGET_MIN_DISTANCE, draw_targets

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
CASE1 = CONFIGS / "paper_case1.yaml"
CASE2 = CONFIGS / "paper_case2.yaml"


def test_the_plan_is_every_combination_once() -> None:
    """Runs = bases × levels × grid × seeds, each combination once, the seed varying fastest."""
    spec = SweepSpec(
        bases=[{"config": CASE1}, {"config": CASE2}],
        kinematic_error=[0.0, 0.2],
        mode=["continuous", "sampled"],
        grid={"controller.gains.k_p": [100.0, 200.0, 300.0]},
        seeds=3,
    )
    plan = plan_sweep(spec)
    assert len(plan.runs) == 2 * 2 * 2 * 3 * 3
    combos = [
        tuple(
            dict(run.columns)[c]
            for c in ("base", "kinematic_error", "mode", "controller.gains.k_p", "seed")
        )
        for run in plan.runs
    ]
    expected = list(
        itertools.product(
            ["paper_case1", "paper_case2"],
            [0.0, 0.2],
            ["continuous", "sampled"],
            [100.0, 200.0, 300.0],
            [1, 2, 3],
        )
    )
    assert combos == expected
    assert [run.index for run in plan.runs] == list(range(len(plan.runs)))
    assert len({run.run_id for run in plan.runs}) == len(plan.runs)
    assert plan.input_columns == (
        "base",
        "kinematic_error",
        "mode",
        "controller.gains.k_p",
        "seed",
    )
    assert plan.axes == ("base", "kinematic_error", "mode", "controller.gains.k_p")


def test_run_ids_depend_on_the_inputs_only() -> None:
    """Ids are the same when planned again, with the grid keys reordered, or in a larger spec."""
    common = {"bases": [{"config": CASE1}], "kinematic_error": [0.1], "seeds": 2}
    gains = {"controller.gains.k_p": [100.0], "controller.gains.alpha": [5.0]}
    first = plan_sweep(SweepSpec(**common, grid=gains))
    again = plan_sweep(SweepSpec(**common, grid=dict(reversed(gains.items()))))
    larger = plan_sweep(
        SweepSpec(
            **{**common, "seeds": 4, "kinematic_error": [0.1, 0.3]},
            grid=gains,
        )
    )
    ids = [run.run_id for run in first.runs]
    assert ids == [run.run_id for run in again.runs]
    assert set(ids) < {run.run_id for run in larger.runs}
    other_tolerance = plan_sweep(SweepSpec(**common, grid=gains, tolerance=2e-3))
    assert not set(ids) & {run.run_id for run in other_tolerance.runs}
    unchecked = plan_sweep(SweepSpec(**common, grid=gains, collisions=False))
    assert not set(ids) & {run.run_id for run in unchecked.runs}


def test_drawn_targets_are_reachable_and_away_from_the_start() -> None:
    """Each drawn target is reached by inverse kinematics within the limits, ≥ 5 cm away.

    The draw uses forward kinematics of random configurations; inverse kinematics (another
    algorithm) must find a joint position within the limits for each.
    """
    arm = ArmModel.from_example_robot_data("ur5", tip="tool0")
    start = arm.position(np.zeros(arm.n))
    targets = draw_targets(arm, start, 6, seed=3)
    for target in targets:
        solution = inverse_kinematics(arm, target)
        assert solution.converged
        assert np.all(solution.q >= arm.lower_limits) and np.all(solution.q <= arm.upper_limits)
        assert np.linalg.norm(np.asarray(target) - start) >= TARGET_MIN_DISTANCE
    assert draw_targets(arm, start, 6, seed=3) == targets
    assert draw_targets(arm, start, 8, seed=3)[:6] == targets  # more targets keep the first
    assert draw_targets(arm, start, 6, seed=4) != targets
    assert 0.0 < LIMIT_MARGIN < 0.5


def test_targets_axis_columns_and_inputs() -> None:
    """``targets: K`` gives K targets per base, their index and components as columns."""
    spec = SweepSpec(bases=[{"config": CASE1}], targets=3, overrides={"horizon": 0.2})
    plan = plan_sweep(spec)
    assert [dict(run.columns)["target"] for run in plan.runs] == [0, 1, 2]
    for run in plan.runs:
        columns = dict(run.columns)
        assert run.inputs.target == (columns["target_x"], columns["target_y"])
        assert scenario_for_run(run.recipe, run.inputs, run.overrides).target == run.inputs.target


def test_an_arm_run_is_the_builders_scenario() -> None:
    """An arm base's run equals scenario_from_arm with the run's named inputs, then the paths."""
    target = (0.4, 0.2, 0.5)
    spec = SweepSpec(
        bases=[{"robot": "ur5", "tip": "tool0", "target": target}],
        kinematic_error=[0.2],
        actuator_error=[0.3],
        mode=["sampled"],
        seeds=[7],
        overrides={"horizon": 2.0},
    )
    (run,) = plan_sweep(spec).runs
    arm = ArmModel.from_example_robot_data("ur5", tip="tool0")
    direct = scenario_from_arm(
        arm,
        target,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=7,
        mode="sampled",
        example_robot_data="ur5",
    ).model_copy(update={"horizon": 2.0})
    assert scenario_for_run(run.recipe, run.inputs, run.overrides) == direct


@pytest.mark.parametrize("composite", [[], ["--no-composite"]])
def test_an_arm_run_is_what_rled_control_run_builds(composite: list[str]) -> None:
    """An arm base given as ``rled-control run --robot`` options builds that command's scenario.

    Everything equal, the builder's predicted horizon, a locked joint and the composite
    term's Γ (by its rule, or 0 with ``--no-composite``) included.
    """
    from rled_control.cli import build_parser
    from rled_control.commands.run import scenario_from_arguments
    from rled_control.commands.sweep import spec_from_arguments

    arm = ["--robot", "ur5", "--tip", "tool0", "--lock", "wrist_3_joint=0.3"]
    options = [
        *("--kinematic-error", "0.2", "--actuator-error", "0.3", "--mode", "sampled"),
        *composite,
    ]
    target = ["--target", "0.4", "0.2", "0.5"]
    parser = build_parser()
    command, _ = scenario_from_arguments(
        parser.parse_args(["run", *arm, *target, *options, "--seed", "7"])
    )
    spec = spec_from_arguments(
        parser.parse_args(["sweep", *arm, *target, *options, "--seeds", "7"])
    )
    run = plan_sweep(spec).runs[-1]
    assert run.inputs.seed == 7
    built = scenario_for_run(run.recipe, run.inputs, run.overrides)
    assert built == command
    assert built.robot.locked_joints == {"wrist_3_joint": 0.3}
    Gamma = np.asarray(built.controller.gains.Gamma, dtype=float)
    assert np.all(Gamma == 0.0) if composite else np.all(Gamma > 0.0)


def test_a_config_runs_estimates_are_redrawn_around_the_truth() -> None:
    """kinematic_error redraws θ̂_J and its bounds by draw_estimates; the motor estimates stay.

    The true θ_J is the URDF's (l1, l2 + l_o cos q0, l_o sin q0) = (0.4318, 0.605005, 0.1) m,
    computed here from the model, not read from the sweep.
    """
    config = load_scenario(CASE2)
    spec = SweepSpec(bases=[{"config": CASE2}], kinematic_error=[0.3], seeds=[5])
    (run,) = plan_sweep(spec).runs
    scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
    truth = config.resolve()
    np.testing.assert_allclose(
        truth.theta_J_true, [0.4318, 0.4318 + 0.2 * np.cos(np.pi / 6), 0.2 * np.sin(np.pi / 6)]
    )
    drawn = draw_estimates(truth.theta_J_true, truth.actuators, 0.3, 0.0, 5)
    names = truth.regressor.names
    assert scenario.controller.estimates.theta_J == dict(
        zip(names, drawn.theta_J.tolist(), strict=True)
    )
    assert scenario.controller.bounds.theta_J_min == dict(
        zip(names, drawn.theta_J_min.tolist(), strict=True)
    )
    assert scenario.controller.bounds.theta_J_max == dict(
        zip(names, drawn.theta_J_max.tolist(), strict=True)
    )
    relative = np.abs(drawn.theta_J / truth.theta_J_true - 1.0)
    assert np.all((relative >= 0.15 - 1e-12) & (relative <= 0.3 + 1e-12))
    for name in ("L_hat", "R_hat", "K_E_hat", "K_N_hat", "K_N_prime_hat"):
        assert getattr(scenario.controller.estimates, name) == getattr(
            config.controller.estimates, name
        )
    assert scenario.controller.gains == config.controller.gains


def test_actuator_error_redraws_the_motor_estimates() -> None:
    """actuator_error redraws L̂, R̂, K̂_E, K̂_N = K̂'_N around the config's true motors."""
    config = load_scenario(CASE1)
    spec = SweepSpec(bases=[{"config": CASE1}], actuator_error=[0.5], seeds=[2])
    (run,) = plan_sweep(spec).runs
    scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
    truth = config.resolve()
    drawn = draw_estimates(truth.theta_J_true, truth.actuators, 0.0, 0.5, 2)
    assert scenario.controller.estimates.L_hat == tuple(drawn.inductance.tolist())
    assert scenario.controller.estimates.R_hat == tuple(drawn.resistance.tolist())
    assert scenario.controller.estimates.K_E_hat == tuple(drawn.back_emf.tolist())
    assert scenario.controller.estimates.K_N_hat == tuple(drawn.torque_constant.tolist())
    assert scenario.controller.estimates.K_N_prime_hat == scenario.controller.estimates.K_N_hat
    assert scenario.controller.estimates.theta_J == config.controller.estimates.theta_J


def test_paths_and_named_inputs_reach_the_scenario() -> None:
    """Overrides, grid points and modes are the run's scenario fields; the seed seeds the noise."""
    spec = SweepSpec(
        bases=[{"config": CASE1}],
        overrides={
            "horizon": 0.4,
            "simulation.mode": "sampled",
            "simulation.noise.position_std": 1e-4,
        },
        grid={
            "controller.estimates.L_hat[1]": [2.0],
            "controller.estimates.theta_J['joint2.x']": [0.45],
        },
        seeds=[11],
    )
    (run,) = plan_sweep(spec).runs
    scenario = scenario_for_run(run.recipe, run.inputs, run.overrides)
    assert scenario.horizon == 0.4 and scenario.simulation.mode == "sampled"
    assert scenario.controller.estimates.L_hat == (2.5, 2.0)
    assert scenario.controller.estimates.theta_J["joint2.x"] == 0.45
    assert scenario.simulation.noise is not None and scenario.simulation.noise.seed == 11
    assert dict(run.columns)["controller.estimates.L_hat[1]"] == 2.0


def test_random_draws_are_seeded_and_keep_their_order() -> None:
    """Draw k is the same whatever the count, inside its range, and differs with the seed."""

    def draws(count: int, seed: int) -> list[float]:
        spec = SweepSpec(
            bases=[{"config": CASE1}],
            random={
                "count": count,
                "seed": seed,
                "axes": {"controller.gains.alpha": {"uniform": [2, 8]}},
            },
        )
        return [dict(run.columns)["controller.gains.alpha"] for run in plan_sweep(spec).runs]

    assert draws(5, 0)[:3] == draws(3, 0)
    assert all(2.0 <= value <= 8.0 for value in draws(5, 0))
    assert draws(3, 1) != draws(3, 0)


@pytest.mark.parametrize("count", [1, 4])
def test_seed_counts_give_seeds_one_to_n(count: int) -> None:
    """``seeds: N`` runs the seeds 1..N."""
    spec = SweepSpec(bases=[{"config": CASE1}], kinematic_error=[0.1], seeds=count)
    assert [run.inputs.seed for run in plan_sweep(spec).runs] == list(range(1, count + 1))
