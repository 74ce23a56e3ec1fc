"""The any-arm builder's planned path: written, run, refused, summarised, checked, off."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control import ArmModel, simulate, summarize
from rled_control.arm.synthetic import planar_arm_urdf
from rled_control.cli import main
from rled_control.commands.run_summary import format_summary
from rled_control.design.from_arm import default_horizon, scenario_from_arm
from rled_control.design.path_planning import LIMIT_MARGIN
from rled_control.design.path_rules import (
    NARROWING_SHARE,
    NULL_SPACE_RATE,
    null_space_gain,
)
from rled_control.errors import ConfigError, PathPlanningError
from rled_control.kinematics import KinematicRegressor
from rled_control.scenario import Scenario

# the planar 3-link case of tests/test_path_planning.py: the believed descent from PLANAR_Q0
# is held in joint 3's barrier zone about 1 m short; the target needs the elbow flipped
PLANAR_Q0 = [1.032, 0.051, 1.716]
PLANAR_TARGET = [0.1082, -0.7797]
#: The builder's YAML without a path, written by main (7980b0e, before the path existed)
#: with the generator in this file's docstring of :func:`test_no_path_is_the_builder_before`.
NO_PATH_YAML = Path(__file__).parent / "data" / "from_arm_no_path.yaml"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("from_arm_path")


def planar(folder: Path, links: tuple[float, ...] | None = None, collision: bool = False) -> Path:
    """A planar arm's URDF (3 links by default) in ``folder``."""
    name = f"planar_{len(links) if links else 3}_{collision}.urdf"
    path = folder / name
    text = (
        planar_arm_urdf(links, collision=collision)
        if links
        else planar_arm_urdf(collision=collision)
    )
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def elbow(folder: Path) -> tuple[ArmModel, Scenario, Scenario]:
    """The planar 3-link arm, and its scenarios with and without the path."""
    arm = ArmModel.from_urdf(planar(folder), "tip", task_axes="xy")
    with_path = scenario_from_arm(arm, PLANAR_TARGET, q0=PLANAR_Q0)
    without = scenario_from_arm(arm, PLANAR_TARGET, q0=PLANAR_Q0, path=False)
    return arm, with_path, without


@pytest.fixture(scope="module")
def elbow_runs(elbow: tuple[ArmModel, Scenario, Scenario]) -> tuple[Any, Any]:
    _, with_path, without = elbow
    return simulate(with_path, progress=False), simulate(without, progress=False)


def test_the_path_is_written_and_reaches_what_the_pathless_law_cannot(elbow, elbow_runs):
    """With the path the run (compiled, continuous) reaches a target the paper's law misses.

    The scenario carries ``controller.reference_path`` (knots from q0 to the planner's goal,
    θ_J the drawn estimates, feed-forward on, k_N by the rule, the notes), it reads back from
    its YAML, the horizon is T* + the default horizon of the rules' predicted settling; the
    run reaches 1 mm before its horizon. Without the path the run is held > 0.5 m short.
    """
    arm, with_path, without = elbow
    section = with_path.controller.reference_path
    assert section is not None and without.controller.reference_path is None
    assert section.kind == "straight" and section.feed_forward
    assert section.knots.positions[0] == tuple(PLANAR_Q0)
    assert section.goal == section.knots.positions[-1]
    regressor = KinematicRegressor(arm)
    assert section.theta_J == dict(zip(regressor.names, regressor.theta_nominal, strict=True))
    assert Scenario.from_yaml_text(with_path.to_yaml()) == with_path
    resolved = with_path.resolve()
    end = section.knots.times[-1]
    settling = resolved_gains(arm, with_path).predicted_settling_time
    assert with_path.horizon == end + default_horizon(settling)
    path_run, plain_run = elbow_runs
    assert path_run.record.backend.name == "compiled"
    assert resolved.controller().desired_current_law.reference_path is not None
    path_summary = summarize(path_run, arm=arm)
    assert path_summary.reached and path_summary.settling_time < with_path.horizon
    plain = summarize(plain_run, arm=arm)
    assert not plain.reached and plain.final_error_norm > 0.5


def resolved_gains(arm: ArmModel, scenario: Scenario) -> Any:
    """The default rules' gains the builder used for this scenario (its start and drawn θ̂)."""
    from rled_control.design.motors import default_actuators
    from rled_control.design.spid_rules import default_gains
    from rled_control.design.uncertainty import draw_estimates

    regressor = KinematicRegressor(arm)
    drawn = draw_estimates(regressor.theta_nominal, default_actuators(arm), 0.0, 0.0, 0)
    return default_gains(
        arm,
        regressor=regressor,
        theta_J=drawn.theta_J,
        start=np.asarray(scenario.initial_state.q0),
        target=np.asarray(scenario.target),
        inductance=drawn.inductance,
        resistance=drawn.resistance,
        back_emf=drawn.back_emf,
        torque_constant=drawn.torque_constant,
    )


def test_null_space_gain_rule(elbow, folder: Path) -> None:
    """k_N: α k_N = min(3 r, α σ̄²) for n > m, and 0 for a non-redundant arm."""
    arm, with_path, _ = elbow
    gains = resolved_gains(arm, with_path)
    k_N = with_path.controller.reference_path.null_space_gain
    assert k_N == null_space_gain(arm, gains) > 0.0
    alpha = float(gains.gains.alpha)
    assert alpha * k_N == pytest.approx(min(NULL_SPACE_RATE, alpha * gains.sigma_max**2))
    two = ArmModel.from_urdf(planar(folder, (0.4, 0.35)), "tip", task_axes="xy")
    scenario = scenario_from_arm(two, [0.3, 0.4], q0=[0.3, 0.8])
    assert scenario.controller.reference_path.null_space_gain == 0.0


def test_no_path_is_the_builder_before(folder: Path) -> None:
    """``path=False`` writes, to the character, the YAML main's builder wrote before the path.

    The file was written by main at 7980b0e (given start, and the default start searched by
    believed flow, sampled mode with drawn errors) on the planar 3-link arm; only the URDF's
    temporary path and package folders are put back in.
    """
    urdf = planar(folder)
    arm = ArmModel.from_urdf(urdf, "tip", task_axes="xy")
    texts = [
        scenario_from_arm(arm, PLANAR_TARGET, q0=PLANAR_Q0, path=False).to_yaml(),
        scenario_from_arm(
            arm,
            [0.3, 0.5],
            kinematic_error=0.2,
            actuator_error=0.3,
            seed=3,
            mode="sampled",
            path=False,
        ).to_yaml(),
    ]
    folders = re.compile(r"package_dirs: \[[^\]]*\]")  # the temporary folder and its parents
    mine = "---\n".join(
        folders.sub("package_dirs: {package_dirs}", text.replace(str(urdf), "{urdf}"))
        for text in texts
    )
    assert mine == NO_PATH_YAML.read_text()


def test_a_goal_inside_a_barrier_zone_narrows_that_zone(folder: Path) -> None:
    """A reachable target whose goal lies in joint 2's zone: that zone is narrowed, not refused.

    A planar 2-link arm folded to q2 = 2.55, inside the zone 2.3-2.8 of the ±2.8 limits (the
    planner refuses it with reason ``ik``): the builder writes a zone ρ'₂ = β d/(1 + μ) (d
    the goal's distance from the limit), keeps the other zone and every strength, and the run
    reaches the target. The fold q2 = 2.7 of tests/test_path_planning.py, closer to the limit
    than the floor allows (ρ' ≥ ρ/4), is still refused by the planner, and a target out of the
    true reach by the builder before it plans (ConfigError).
    """
    urdf = planar(folder, (0.4, 0.35))
    arm = ArmModel.from_urdf(urdf, "tip", task_axes="xy")
    regressor = KinematicRegressor(arm)
    target = regressor.position(np.array([0.0, 2.55]), regressor.theta_nominal)
    free = scenario_from_arm(arm, target, q0=[0.3, 0.5], path=False)
    built = scenario_from_arm(arm, target, q0=[0.3, 0.5])
    rule = free.controller.limit_avoidance
    zone = built.controller.limit_avoidance
    goal = np.asarray(built.controller.reference_path.goal)
    assert zone.strength == rule.strength and zone.width[0] == rule.width[0]
    assert zone.width[1] < rule.width[1]
    distance = float(arm.upper_limits[1] - abs(goal[1]))
    assert distance >= (1.0 + LIMIT_MARGIN) * zone.width[1]  # the goal outside, by the margin
    assert zone.width[1] == pytest.approx(
        NARROWING_SHARE * (arm.upper_limits[1] - 2.55) / (1.0 + LIMIT_MARGIN), rel=1e-4
    )
    run = simulate(built, progress=False)
    assert summarize(run, arm=arm).reached
    at_limit = regressor.position(np.array([0.0, 2.7]), regressor.theta_nominal)
    with pytest.raises(PathPlanningError) as refused:
        scenario_from_arm(arm, at_limit, q0=[0.3, 0.5])
    assert refused.value.reason == "ik" and "barrier zones" in refused.value.blocker
    with pytest.raises(ConfigError, match="out of reach of the arm"):  # the true reach, first
        scenario_from_arm(arm, [3.0, 0.0], q0=[0.3, 0.5])


def test_summary_names_the_path(elbow, elbow_runs) -> None:
    """summary: path kind, planning time and T* from the record's scenario; None without."""
    arm, with_path, _ = elbow
    path_run, plain_run = elbow_runs
    section = with_path.controller.reference_path
    data = summarize(path_run, arm=arm).to_dict()
    assert data["path_kind"] == "straight"
    assert data["planning_time"] == section.planning_time
    assert data["path_end_time"] == section.knots.times[-1]
    assert "straight, arrives at X_d at T* =" in format_summary(data)
    plain = summarize(plain_run, arm=arm).to_dict()
    assert (plain["path_kind"], plain["planning_time"], plain["path_end_time"]) == (
        "none",
        None,
        None,
    )
    assert "none (the constant set-point X_d)" in format_summary(plain)


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(args)
    return code, capsys.readouterr().err


def test_cli_refusals_exit_2_before_simulating(
    folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A refused plan exits 2 with one line naming the reason and the blocker; nothing written.

    A target out of the true reach (the builder's check, before planning), a start in self-collision
    (``start_in_collision``, the pair, and how to allow it); with ``--allow-start-collision``
    the same start is planned from (``check`` then evaluates it: exit 0); the path's flags
    with a CONFIG are refused.
    """
    urdf = str(planar(folder, collision=True))
    arm_options = ["--urdf", urdf, "--tip", "tip", "--task-axes", "xy"]
    out = tmp_path / "out"
    code, err = run_cli(["run", *arm_options, "--target", "3", "0", "--out", str(out)], capsys)
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1 and "target: X_d = [3.0, 0.0] m is out of reach" in err
    folded = ["--q0", "0", "2.5", "2.5", "--target", "0.3", "0.5"]
    code, err = run_cli(["run", *arm_options, *folded, "--out", str(out)], capsys)
    assert code == 2 and not out.exists()
    assert "path planning refused (start_in_collision)" in err and "link1-link3" in err
    assert "--allow-start-collision" in err
    code, err = run_cli(["check", *arm_options, *folded, "--allow-start-collision"], capsys)
    assert code == 0, err
    config = tmp_path / "scenario.yaml"
    config.write_text(scenario_from_arm_text(urdf))
    code, err = run_cli(["run", str(config), "--no-path"], capsys)
    assert code == 2 and "--no-path cannot apply to CONFIG" in err


def scenario_from_arm_text(urdf: str) -> str:
    arm = ArmModel.from_urdf(urdf, "tip", task_axes="xy")
    return scenario_from_arm(arm, [0.3, 0.5], q0=[0.3, 0.5, 0.4], path=False).to_yaml()


def test_check_against_probes_the_whole_path(elbow, monkeypatch: pytest.MonkeyPatch) -> None:
    """The Python/compiled check probes τ inside the path and past T*, not only near 0.

    A Python set-point that differs from the kernel's (by 1 cm) only past T*, or only inside
    (0.05 T*, 0.95 T*), fails the check; the unchanged one passes.
    """
    from rled_control.compiled import build
    from rled_control.compiled.describe import NotCompiledError, describe_loop
    from rled_control.compiled.loop import CompiledLoop
    from rled_control.controllers.desired_current.moving_setpoint import (
        MovingSetpoint,
        SetpointSample,
    )

    _, with_path, _ = elbow
    resolved = with_path.resolve()
    plant, controller = resolved.plant(), resolved.controller()
    module, _ = build.load_kernel()
    loop = CompiledLoop(module, describe_loop(plant, controller))
    loop.check_against(plant, controller)
    original = MovingSetpoint.at

    def past_end(self: MovingSetpoint, tau: float) -> SetpointSample | None:
        if tau < self.end_time:
            return original(self, tau)
        q_end, rate = self.path.trajectory.evaluate(self.end_time)
        return SetpointSample(self._target + 0.01, np.zeros_like(self._target), q_end, rate)

    def inside(self: MovingSetpoint, tau: float) -> SetpointSample | None:
        sample = original(self, tau)
        if sample is None or not 0.05 * self.end_time < tau < 0.95 * self.end_time:
            return sample
        return sample._replace(position=sample.position + 0.01)

    for wrong in (past_end, inside):
        monkeypatch.setattr(MovingSetpoint, "at", wrong)
        with pytest.raises(NotCompiledError, match="differs from the Python one"):
            loop.check_against(plant, controller)
    monkeypatch.setattr(MovingSetpoint, "at", original)
    loop.check_against(plant, controller)


def test_export_of_a_saved_run_draws_its_recorded_path(
    elbow, elbow_runs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``rled-control export`` of a saved result draws the ghost when its scenario has a path.

    The path is re-read from the record's YAML (``saved_path`` equals the scenario's knots);
    the page then draws it (its legend names the ghost, which it does exactly when the scene
    has the ``planned_path`` nodes), and a run without a path has none.
    """
    from rled_control.commands.export import saved_path
    from rled_control.results.result import SimulationResult

    pages = []
    for name, run in zip(("path", "plain"), elbow_runs, strict=True):
        saved = SimulationResult.load(run.save(tmp_path / f"{name}.npz"))
        page = tmp_path / f"{name}.html"
        assert main(["export", str(tmp_path / f"{name}.npz"), str(page)]) == 0
        pages.append((saved, page.read_text(encoding="utf-8")))
    (with_path, path_page), (without, plain_page) = pages
    trajectory = saved_path(with_path)
    knots = elbow[1].controller.reference_path.knots
    assert trajectory is not None
    np.testing.assert_array_equal(trajectory.times, knots.times)
    np.testing.assert_array_equal(trajectory.positions, knots.positions)
    assert saved_path(without) is None
    legend = "planned path q<sub>p</sub>(t): ghost arm"
    assert legend in path_page and legend not in plain_page
    capsys.readouterr()


def test_two_builds_are_equal_but_for_the_wall_time_note(elbow) -> None:
    """Two builds of one scenario are equal (and hash alike) though their planning times differ.

    The note is a wall time the law does not read; any other field of the section counts.
    """
    arm, with_path, _ = elbow
    again = scenario_from_arm(arm, PLANAR_TARGET, q0=PLANAR_Q0)
    section, other = with_path.controller.reference_path, again.controller.reference_path
    assert section.planning_time != other.planning_time
    assert again == with_path and hash(other) == hash(section)
    assert other.model_copy(update={"null_space_gain": 0.0}) != section


def test_velocity_shaping_switch(elbow, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    """``--velocity-shaping`` writes the section by its rules at the planned goal.

    Off by default; either spelling with a CONFIG is refused, exit 2.
    """
    from rled_control.design.velocity_shaping import NU, velocity_shaping_section

    arm, with_path, _ = elbow
    assert with_path.controller.velocity_shaping is None
    shaped = scenario_from_arm(arm, PLANAR_TARGET, q0=PLANAR_Q0, velocity_shaping=True)
    section = shaped.controller.velocity_shaping
    assert section is not None and section.nu == NU
    controller = shaped.resolve().controller()
    assert controller.desired_current_law.velocity_shaping is not None
    theta = np.asarray(controller.initial_estimates.theta_J, dtype=float)
    goal = np.asarray(shaped.controller.reference_path.goal, dtype=float)
    expected = velocity_shaping_section(arm, KinematicRegressor(arm), theta, goal)
    assert section.scale == pytest.approx(expected["scale"], rel=1e-12)
    config = tmp_path / "scenario.yaml"
    config.write_text(with_path.to_yaml())
    for flag in ("--velocity-shaping", "--no-velocity-shaping"):
        code, err = run_cli(["check", str(config), flag], capsys)
        assert code == 2 and "velocity-shaping cannot apply to CONFIG" in err


def test_a_target_the_believed_arm_falls_short_of_is_planned_and_reached(folder: Path) -> None:
    """A target the true arm reaches and the believed one does not: planned, run, reached.

    A planar 2-link arm (0.4 m, 0.35 m) to a target 0.73 m out; seed 1 draws lengths summing
    to 0.712 m (±20 %), so no believed configuration reaches X_d (residual 1.8 cm), far inside
    the kinematic bound B = Σ max(θ̂ − θ_min, θ_max − θ̂). The plan's goal is the closest
    believed one (its residual recorded in the section's notes), the offset of the moving
    set-point makes X_r(T*) = X_d, and the run reaches 1 mm. A target out of the true reach
    within B is planned and refused by the resolution (the true reach); one beyond B is
    refused by the planner (``ik``, naming the bound).
    """
    from rled_control.design.uncertainty import draw_estimates
    from rled_control.errors import ConfigError

    arm = ArmModel.from_urdf(planar(folder, (0.4, 0.35)), "tip", task_axes="xy")
    options: dict[str, Any] = {"q0": [0.3, 0.5], "kinematic_error": 0.2, "seed": 1}
    built = scenario_from_arm(arm, [0.73, 0.0], **options)
    section = built.controller.reference_path
    theta = np.array(list(section.theta_J.values()))
    assert float(np.sum(theta)) < 0.73  # the believed arm falls short
    assert section.goal_residual == pytest.approx(0.73 - float(np.sum(theta)), abs=1e-4)
    assert Scenario.from_yaml_text(built.to_yaml()).controller.reference_path == section
    assert summarize(simulate(built, progress=False), arm=arm).reached
    with pytest.raises(ConfigError, match="out of reach"):  # 5 cm past the true reach
        scenario_from_arm(arm, [0.8, 0.0], **options)  # the builder checks it before planning
    from rled_control.design.path_planning.goal import kinematic_reach_bound

    regressor = KinematicRegressor(arm)
    drawn = draw_estimates(regressor.theta_nominal, _actuators(arm), 0.2, 0.0, 1)
    bound = kinematic_reach_bound(drawn.theta_J, drawn.theta_J_min, drawn.theta_J_max)
    assert 0.8 - 0.712 < bound < 1.2 - 0.712
    # past the bound is also past the true reach (the true θ_J is in the box): the builder's
    # reach check refuses it first; the planner's own refusal is tests/test_path_planning.py's
    with pytest.raises(ConfigError, match="out of reach"):
        scenario_from_arm(arm, [1.2, 0.0], **options)


def _actuators(arm: ArmModel) -> Any:
    from rled_control.design.motors import default_actuators

    return default_actuators(arm)
